"""Keeping idle CPUs quick to wake while the server runs: a PM QoS request on /dev/cpu_dma_latency.

Every target and every reply wakes a thread somewhere (Zenoh's receive and transmit
threads, the client's receiver). A CPU that went idle halts, and on a virtual machine
waking a halted vCPU costs tens of microseconds per wake-up. Holding a CPU latency
request of 0 us keeps idle CPUs in their polling state instead, as real-time Linux
set-ups do (cyclictest, tuned's latency-performance profile). Measured on the 2-vCPU
development VM with pdq-bench loop, 15 s runs alternating without/with the request:
round trip p50 178 / 112 us and 187 / 91 us, receive-to-publish p99 114 / 50 us and
125 / 62 us.

The price is power: idle CPUs spin while the request is held. The kernel drops the
request when the file closes, also when the process dies, so nothing outlives the server.
Asked for and reported, never required: without write access to the device (not root,
a container) the server runs on without it.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

from pdqik.server.runtime.errors import ServerOptionsError

DEVICE = Path("/dev/cpu_dma_latency")
DEFAULT_IDLE_LATENCY_US = 0
MAX_IDLE_LATENCY_US = 2_000_000_000  # the kernel's "no constraint"
OFF = "off"


def parse_idle_latency(text: str) -> int | None:
    """The --idle-latency-us value: microseconds 0..MAX_IDLE_LATENCY_US, or None for "off".

    Raises:
        ServerOptionsError: neither "off" nor an integer in range.
    """
    if text.strip().lower() == OFF:
        return None
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= MAX_IDLE_LATENCY_US:
        raise ServerOptionsError(
            f"idle latency {text!r} is not 'off' or a whole number of us in 0.."
            f"{MAX_IDLE_LATENCY_US}; use 0 (idle CPUs poll, fastest wake-ups) or 'off'"
        )
    return value


@dataclass(frozen=True, slots=True)
class IdleLatencyReport:
    """What was asked of the kernel and what it granted.

    Attributes:
        requested_us: The latency asked for, us (None = not asked).
        granted: True while the request is held.
        error: Why it was refused ("" when granted or not asked).
        device: The PM QoS device used.
    """

    requested_us: int | None
    granted: bool
    error: str
    device: str

    def summary(self) -> str:
        """One line for the start-up log."""
        if self.requested_us is None:
            return "idle latency not requested"
        if self.granted:
            return f"idle CPUs held to {self.requested_us} us wake-up latency ({self.device})"
        return f"idle latency {self.requested_us} us refused: {self.error}"

    def as_dict(self) -> dict:
        """The report as plain JSON values."""
        return {
            "requested_us": self.requested_us,
            "granted": self.granted,
            "error": self.error,
            "device": self.device,
        }


class IdleLatencyRequest:
    """Holds a CPU latency request until close() (or the end of a ``with`` block).

    Args:
        latency_us: The wake-up latency idle CPUs must keep, us; None asks nothing.
        device: The PM QoS device.
    """

    def __init__(self, latency_us: int | None, device: Path = DEVICE) -> None:
        self._file = None
        error = ""
        if latency_us is not None:
            try:
                self._file = open(device, "wb", buffering=0)  # noqa: SIM115 - the request lasts while it is open
                self._file.write(struct.pack("<i", latency_us))
            except OSError as exc:
                self.close()
                error = f"{type(exc).__name__}: {exc.strerror or exc} ({device})"
        self.report = IdleLatencyReport(latency_us, self._file is not None, error, str(device))

    def close(self) -> None:
        """Releases the request (the kernel forgets it as the file closes)."""
        f, self._file = self._file, None
        if f is not None:
            f.close()

    def __enter__(self) -> IdleLatencyRequest:
        return self

    def __exit__(self, *_exc) -> None:
        self.close()
