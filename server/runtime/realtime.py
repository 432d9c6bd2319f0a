"""Optional real-time settings for the loop thread: CPU affinity and SCHED_FIFO.

Both are asked for, tried and reported, never required: in a container or without
CAP_SYS_NICE SCHED_FIFO is refused, and the server runs on as a normal process.
Both apply to the calling thread only (Linux pid 0), so call this from the loop's
thread after the Zenoh session is open: Zenoh's own threads keep every CPU.

Beware of busy-polling under SCHED_FIFO: the kernel's RT throttling
(sched_rt_runtime_us = 950000 of 1000000 on the development VM) then stops the thread
for the rest of every second once it has run 0.95 s. Measured there with --cpu 1
--fifo-priority 10: tick lateness p99 103 us but a maximum of 50 ms. Use SCHED_FIFO
with --busy-hold-s 0 (sleep-then-spin only) or with RT throttling turned off.
"""

from __future__ import annotations

import os
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class RealtimeReport:
    """What was asked for and what the kernel granted.

    Attributes:
        cpus_requested: CPUs the loop thread was to be pinned to (() = not asked).
        cpus: The loop thread's affinity afterwards.
        affinity_error: Why pinning failed ("" when it worked or was not asked).
        fifo_priority_requested: SCHED_FIFO priority asked for (0 = not asked).
        fifo_granted: True when the thread now runs under SCHED_FIFO.
        fifo_error: Why SCHED_FIFO was refused ("" when granted or not asked).
    """

    cpus_requested: tuple[int, ...]
    cpus: tuple[int, ...]
    affinity_error: str
    fifo_priority_requested: int
    fifo_granted: bool
    fifo_error: str

    def summary(self) -> str:
        """One line for the start-up log."""
        parts = [f"cpus={','.join(map(str, self.cpus)) or '?'}"]
        if self.cpus_requested:
            parts.append(
                f"(asked {','.join(map(str, self.cpus_requested))}"
                f"{': ' + self.affinity_error if self.affinity_error else ''})"
            )
        if self.fifo_priority_requested:
            parts.append(
                f"SCHED_FIFO {self.fifo_priority_requested} "
                f"{'granted' if self.fifo_granted else 'refused: ' + self.fifo_error}"
            )
        else:
            parts.append("SCHED_OTHER")
        return " ".join(parts)

    def as_dict(self) -> dict:
        """The report as plain JSON values."""
        return {
            "cpus_requested": list(self.cpus_requested),
            "cpus": list(self.cpus),
            "affinity_error": self.affinity_error,
            "fifo_priority_requested": self.fifo_priority_requested,
            "fifo_granted": self.fifo_granted,
            "fifo_error": self.fifo_error,
        }


def _affinity() -> tuple[int, ...]:
    try:
        return tuple(sorted(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return ()


def apply_realtime(cpus: tuple[int, ...] = (), fifo_priority: int = 0) -> RealtimeReport:
    """Pins the calling thread to ``cpus`` and/or switches it to SCHED_FIFO, as permitted.

    Args:
        cpus: CPU numbers; () leaves the affinity alone.
        fifo_priority: 1..99 asks for SCHED_FIFO at that priority; 0 leaves it.

    Returns:
        What was granted; failures are reported, never raised.
    """
    affinity_error = fifo_error = ""
    if cpus:
        try:
            os.sched_setaffinity(0, set(cpus))
        except (AttributeError, OSError, ValueError) as exc:
            affinity_error = f"{type(exc).__name__}: {exc}"
    granted = False
    if fifo_priority:
        try:
            low, high = os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(os.SCHED_FIFO)
            if not low <= fifo_priority <= high:
                raise ValueError(f"priority {fifo_priority} is outside {low}..{high}")
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(fifo_priority))
            granted = os.sched_getscheduler(0) == os.SCHED_FIFO
        except (AttributeError, OSError, ValueError) as exc:
            fifo_error = f"{type(exc).__name__}: {exc}"
    return RealtimeReport(tuple(cpus), _affinity(), affinity_error, fifo_priority, granted, fifo_error)
