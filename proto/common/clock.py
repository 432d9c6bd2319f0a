"""Absolute-deadline pacing on the monotonic clock: sleep, then spin the last few hundred us.

Plain ``time.sleep`` pacing reached 13 ms lateness at p99 on the 2-vCPU development
machine: the kernel wakes a sleeper late whenever the other vCPU is busy. Sleeping
until ``spin`` before the deadline and then spinning on ``time.monotonic_ns`` kept
the lateness near 0.1-0.5 ms. Deadlines are absolute (start + k * period), so
lateness never accumulates into drift; a schedule that falls more than a period
behind skips the ticks it missed and counts them instead of bursting to catch up.
"""

from __future__ import annotations

import math
import time
from typing import Protocol

from pdqik.common.errors import ClockError

DEFAULT_SPIN_US = 300.0  # the spin window that kept lateness near 0.1-0.5 ms here
MAX_RATE_HZ = 100_000.0
_NS_PER_S = 1_000_000_000


class Clock(Protocol):
    """What a loop needs of time: a monotonic reading and a sleep. Tests inject their own."""

    def now_ns(self) -> int:
        """Monotonic time, ns."""
        ...

    def sleep(self, seconds: float) -> None:
        """Blocks for about ``seconds``, s."""
        ...


class MonotonicClock:
    """The process's monotonic clock (time.monotonic_ns, time.sleep)."""

    now_ns = staticmethod(time.monotonic_ns)
    sleep = staticmethod(time.sleep)


#: The clock every program uses.
MONOTONIC = MonotonicClock()


def _checked(name: str, value: object, low: float, high: float, hint: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not low <= value <= high:
        raise ClockError(f"{name} = {value!r} is outside [{low:g}, {high:g}]; {hint}")
    return float(value)


def sleep_until(deadline_ns: int, spin_ns: int, yield_gil: bool = False) -> int:
    """Waits until ``time.monotonic_ns() >= deadline_ns``; returns the lateness in ns.

    Sleeps while more than ``spin_ns`` remain, then spins (the GIL is held while
    spinning: keep ``spin_ns`` short in a process with other Python threads).

    Args:
        deadline_ns: Absolute time on time.monotonic_ns(), ns.
        spin_ns: Length of the final busy wait, ns (>= 0).

    Returns:
        How late the wait returned, ns (>= 0).
    """
    now = time.monotonic_ns()
    remaining = deadline_ns - now - spin_ns
    if remaining > 0:
        time.sleep(remaining / _NS_PER_S)
        now = time.monotonic_ns()
    if yield_gil:
        # time.sleep(0) hands the GIL over on every turn, so that other Python threads of the
        # process (a client's Zenoh callbacks) are not held off for the 5 ms switch interval
        while now < deadline_ns:
            time.sleep(0)
            now = time.monotonic_ns()
    else:
        while now < deadline_ns:
            now = time.monotonic_ns()
    return now - deadline_ns


class PeriodicSchedule:
    """Deadlines ``start + k * period`` with no drift, skipping missed ticks.

    Args:
        rate_hz: Ticks per second, (0, MAX_RATE_HZ].
        start_ns: First deadline on time.monotonic_ns(), ns; None = now + one period.

    Attributes:
        period_ns: Time between deadlines, ns.
        next_deadline_ns: The deadline of the next tick, ns.
        ticks: Ticks taken so far.
        skipped: Deadlines passed over because the loop was more than a period late.
        phase_shifts: Times shift_phase() moved the deadlines.
    """

    __slots__ = ("next_deadline_ns", "period_ns", "phase_shifts", "skipped", "ticks")

    def __init__(self, rate_hz: float, start_ns: int | None = None) -> None:
        rate = _checked("rate_hz", rate_hz, 1e-3, MAX_RATE_HZ, "pass the loop rate in Hz, e.g. 1000")
        self.period_ns = max(1, round(_NS_PER_S / rate))
        first = time.monotonic_ns() + self.period_ns if start_ns is None else int(start_ns)
        self.next_deadline_ns = first
        self.ticks = 0
        self.skipped = 0
        self.phase_shifts = 0

    def due(self, now_ns: int) -> bool:
        """True when the next deadline has passed."""
        return now_ns >= self.next_deadline_ns

    def advance(self, now_ns: int) -> int:
        """Takes the due tick: returns its lateness in ns and moves to the next deadline.

        If ``now_ns`` is a whole period or more past the deadline, the deadlines in
        between are skipped (counted in ``skipped``), keeping the phase.
        """
        lateness = now_ns - self.next_deadline_ns
        self.ticks += 1
        behind = lateness // self.period_ns if lateness >= self.period_ns else 0
        self.skipped += behind
        self.next_deadline_ns += (behind + 1) * self.period_ns
        return lateness

    def shift_phase(self, offset_ns: int) -> None:
        """Moves every later deadline by ``offset_ns`` (0 < offset < period), once: the
        deadlines stay absolute, on a new origin."""
        self.next_deadline_ns += offset_ns % self.period_ns
        self.phase_shifts += 1

    def wait(self, spin_ns: int, yield_gil: bool = False) -> int:
        """Sleeps-then-spins to the next deadline and takes the tick; returns its lateness, ns.

        yield_gil: release the GIL while spinning (see sleep_until).
        """
        sleep_until(self.next_deadline_ns, spin_ns, yield_gil)
        return self.advance(time.monotonic_ns())


def spin_ns_from_us(spin_us: float) -> int:
    """Validates a spin window in us and returns it in ns.

    Raises:
        ClockError: negative, non-finite or longer than 1 s.
    """
    value = _checked("spin_us", spin_us, 0.0, 1e6, "pass the busy-wait window in us, e.g. 300")
    if not math.isfinite(value):
        raise ClockError(f"spin_us = {spin_us!r} is not finite; pass e.g. 300")
    return round(value * 1000)
