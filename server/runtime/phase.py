"""Keeping the server's ticks out of the way of the targets it answers.

A target is answered as soon as it arrives, and a tick that falls due meanwhile waits for
the answer (tens of us). Clients stream at a fixed phase of their own clock, so where
their targets land in the server's tick period is fixed too, by luck: with arrivals
just before the ticks a share of the ticks is late every period (measured here: tick
lateness p99 from 2 us to 100 us between runs of the same benchmark, by the phase).

The PhaseKeeper histograms, per window of ticks, how long before the next tick each
target arrived. When more than LATE_SHARE of a window's ticks were late by more than
LATE_NS, it moves the ticks (once, the deadlines stay absolute on a new origin) to the
end of the quietest stretch of GUARD_BINS bins of the period: the place that the fewest
targets arrived shortly before. With several clients of different phases it finds the
largest gap between them. At most one move per MIN_INTERVAL_NS.
"""

from __future__ import annotations

from pdqik.common.clock import PeriodicSchedule

WINDOW_TICKS = 256
LATE_NS = 15_000
LATE_SHARE = 1 / 64  # 4 of 256 ticks: more than that keeps the tick p99 above LATE_NS
BINS = 20  # 50 us per bin at 1 kHz
GUARD_BINS = 4  # the ticks want no arrival in the 4 bins (200 us at 1 kHz) before them
MIN_INTERVAL_NS = 1_000_000_000


class PhaseKeeper:
    """Counts late ticks and target arrivals; moves the tick phase when it pays.

    Args:
        period_ns: The tick period, ns.
    """

    def __init__(self, period_ns: int) -> None:
        self.period_ns = period_ns
        self.arrivals = [0] * BINS
        self._ticks = 0
        self._late = 0
        self._next_shift_ns = 0

    def arrival(self, now_ns: int, next_deadline_ns: int) -> None:
        """Records a target taken in at ``now_ns`` while the next tick is due at
        ``next_deadline_ns``."""
        ahead = (next_deadline_ns - now_ns) % self.period_ns
        self.arrivals[ahead * BINS // self.period_ns] += 1

    def tick(self, schedule: PeriodicSchedule, now_ns: int, lateness_ns: int) -> bool:
        """Counts one tick; at the end of a window, moves the phase if needed.

        Returns:
            True when it moved the phase.
        """
        self._ticks += 1
        if lateness_ns > LATE_NS:
            self._late += 1
        if self._ticks < WINDOW_TICKS:
            return False
        moved = False
        if self._late > LATE_SHARE * WINDOW_TICKS and now_ns >= self._next_shift_ns:
            shift = self.best_shift_ns()
            if shift:
                schedule.shift_phase(shift)
                self._next_shift_ns = now_ns + MIN_INTERVAL_NS
                moved = True
        self._ticks = self._late = 0
        self.arrivals = [0] * BINS
        return moved

    def best_shift_ns(self) -> int:
        """How far to move the ticks (0 < shift < period), or 0 when no phase is quieter.

        Moving the ticks later by s turns an arrival ``ahead`` before the old tick into one
        ``ahead + s`` (mod period) before the new one. The ticks collide with the arrivals
        that come to lie in the GUARD_BINS bins before them; arrivals in the GUARD_BINS bins
        after a tick wait behind its work (the status report, queries). Of the shifts with
        the fewest collisions, the one that leaves the most room after the tick wins.
        """
        bins = self.arrivals

        def guard(start: int) -> int:  # arrivals in bins start .. start+GUARD_BINS-1 (circular)
            return sum(bins[(start + i) % BINS] for i in range(GUARD_BINS))

        def after(start: int) -> int:  # arrivals in the GUARD_BINS bins after the new tick
            return sum(bins[(start - 1 - i) % BINS] for i in range(GUARD_BINS))

        def centred(start: int) -> float:  # arrival-weighted distance from the middle of the gap
            middle = (BINS - 1) / 2  # as far from the tick before as from the tick after
            return sum(n * abs((b - start) % BINS - middle) for b, n in enumerate(bins) if n)

        now = guard(0)
        best = min(range(BINS), key=lambda k: (guard(k), after(k), centred(k)))
        if 2 * guard(best) >= now:  # not clearly quieter: moving would only shuffle
            return 0
        # the old bins best.. come to lie in bins 0.. before the new tick: s = -best bins
        return (self.period_ns - best * self.period_ns // BINS) % self.period_ns
