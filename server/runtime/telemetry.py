"""Loop telemetry: latency percentiles over a sliding window, counters and the compact log line.

Percentiles come from the log-linear histogram of pdqik.common.statistics (integer
nanoseconds, 64 sub-buckets per power of two), so that recording a sample costs a bucket
index and two increments instead of a sort, and the p50/p99/p99.9 of a 10 s window at 1 kHz
are read in microseconds of CPU at the 10 Hz status rate.

The window is a ring of ``slots`` sub-windows; ``rotate`` (called from the loop's
tick) retires the oldest one into the whole-run totals, which are what a benchmark
reads at exit. Compiled code records into a window through its ``compiled`` view (the
stream's answer step, csrc/pdq_answer.c), which always points at the current sub-window.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass

import numpy as np

from pdqik.common.statistics import BUCKETS, Percentiles, bucket_index, count_over, sparse, summarize
from pdqik.proto.status import WireStatus
from pdqik.server.runtime.errors import TelemetryError


class CompiledLatency(ctypes.Structure):
    """pdqw_latency of csrc/pdq_answer.c: where compiled code records a sample of a window (the
    current sub-window's bucket counts, the window's, the sub-window's largest sample)."""

    _fields_ = [
        ("slot", ctypes.c_void_p),
        ("window", ctypes.c_void_p),
        ("slot_max", ctypes.c_void_p),
    ]


class LatencyWindow:
    """One latency metric: a sliding window of ``window_s`` plus whole-run totals.

    Args:
        window_s: Length of the window, s, in (0, 3600].
        slots: Sub-windows the window is made of (the window moves in steps of
            window_s / slots), 2..1000.
        start_ns: time.monotonic_ns() at the start; None = the first rotate.

    Attributes:
        compiled: Where compiled code records samples (CompiledLatency), kept pointing at the
            current sub-window.
    """

    __slots__ = (
        "_cur",
        "_cur_row",
        "_next_rotate_ns",
        "_retired",
        "_retired_max",
        "_rows",
        "_slot_max",
        "_slot_ns",
        "_slots",
        "_window",
        "compiled",
    )

    def __init__(self, window_s: float = 10.0, slots: int = 10, start_ns: int | None = None) -> None:
        if (
            isinstance(window_s, bool)
            or not isinstance(window_s, (int, float))
            or not 0.0 < window_s <= 3600.0
        ):
            raise TelemetryError(
                f"window_s = {window_s!r} is outside (0, 3600] s; "
                f"pass the percentile window in seconds, e.g. 10"
            )
        if isinstance(slots, bool) or not isinstance(slots, int) or not 2 <= slots <= 1000:
            raise TelemetryError(f"slots = {slots!r} is outside 2..1000; e.g. 10")
        self._slot_ns = max(1, round(window_s * 1e9 / slots))
        self._slots = slots
        self._rows = np.zeros((slots, BUCKETS), dtype=np.int64)
        self._window = np.zeros(BUCKETS, dtype=np.int64)
        self._retired = np.zeros(BUCKETS, dtype=np.int64)
        self._slot_max = np.zeros(slots, dtype=np.int64)
        self._retired_max = 0
        self._cur = 0
        self._cur_row = self._rows[0]
        self._next_rotate_ns = None if start_ns is None else start_ns + self._slot_ns
        self.compiled = CompiledLatency(self._cur_row.ctypes.data, self._window.ctypes.data, 0)
        self._point_compiled()

    def _point_compiled(self) -> None:
        self.compiled.slot = self._cur_row.ctypes.data
        self.compiled.slot_max = self._slot_max.ctypes.data + 8 * self._cur

    def record_ns(self, value_ns: int) -> None:
        """Adds one sample, ns (a bucket index and two increments; compiled code records through
        ``compiled`` instead)."""
        i = bucket_index(value_ns)
        self._cur_row[i] += 1
        self._window[i] += 1
        if value_ns > self._slot_max[self._cur]:  # noqa: PLR1730 - a compare, not a call
            self._slot_max[self._cur] = value_ns

    @property
    def next_rotate_ns(self) -> int:
        """When the current sub-window ends, ns (0 before the first rotate: now)."""
        return self._next_rotate_ns or 0

    def rotate(self, now_ns: int) -> None:
        """Retires the sub-windows whose time is over (call at least once per slot)."""
        if self._next_rotate_ns is None:
            self._next_rotate_ns = now_ns + self._slot_ns
            return
        steps = 0
        while now_ns >= self._next_rotate_ns and steps < self._slots:
            self._advance()
            self._next_rotate_ns += self._slot_ns
            steps += 1
        if now_ns >= self._next_rotate_ns:  # idle for more than a window: all retired
            self._next_rotate_ns = now_ns + self._slot_ns

    def _advance(self) -> None:
        nxt = (self._cur + 1) % self._slots
        row = self._rows[nxt]
        self._window -= row
        self._retired += row
        self._retired_max = max(self._retired_max, int(self._slot_max[nxt]))
        row[:] = 0
        self._slot_max[nxt] = 0
        self._cur, self._cur_row = nxt, row
        self._point_compiled()

    @property
    def count(self) -> int:
        """Samples in the sliding window."""
        return int(self._window.sum())

    def window(self) -> Percentiles:
        """Percentiles over the sliding window, us."""
        return summarize(self._window, int(self._slot_max.max()))

    def _totals(self) -> tuple[np.ndarray, int]:
        """Bucket counts and the largest sample (ns) since start."""
        return self._retired + self._window, max(self._retired_max, int(self._slot_max.max()))

    def total(self) -> Percentiles:
        """Percentiles over every sample since start, us."""
        return summarize(*self._totals())

    def total_histogram(self) -> dict:
        """Every sample since start as a sparse histogram (statistics.histogram_percentiles):
        ``{"bucket": [index, ...], "count": [n, ...], "max_ns": largest sample}``."""
        return sparse(*self._totals())

    def total_over(self, thresholds_us: tuple[float, ...]) -> dict[str, int]:
        """Samples since start above each threshold, keyed by the threshold in us.

        A count of late ticks is steadier than a p99 that lies at the knee of the
        distribution. Counted by whole buckets above the threshold's own bucket: samples up
        to 0.8 % above a threshold (in its bucket) are not counted.
        """
        return count_over(self._totals()[0], thresholds_us)


@dataclass(slots=True)
class Counters:
    """Target accounting of one robot since start (mutable: the loop increments it).

    Attributes:
        received: Targets taken from the transport (decodable or not). Once nothing is pending,
            received = answered + superseded + rejected.
        answered: Solutions published for streamed targets (expired ones included).
        superseded: Valid targets skipped for a newer one of the same client.
        rejected: Targets answered with an ErrorReply (too large, busy, out of order included).
        missed: Answered targets whose solution was stamped after their deadline, or expired.
        missed_gc: Misses during which the garbage collector ran.
        missed_solver: Misses where the target was on time when its solve began.
        missed_scheduling: Misses where it was already late before its solve
            (queued behind other work, or the process was not scheduled).
        queries: One-shot solve and info queries answered.
        expired: Targets answered EXPIRED: past their deadline when taken up, not solved.
        too_large: Targets rejected TOO_LARGE (payload or string over its cap).
        busy: Targets rejected BUSY (from one client more than max_clients).
        out_of_order: Targets rejected SUPERSEDED (sequence not above its client's last).
        queries_busy: Queries answered BUSY (over the per-tick cap or time budget).
        last_sequence: Sequence of the last answered target.
        last_target_ns: time.monotonic_ns() of the last valid target, 0 = none yet.
    """

    received: int = 0
    answered: int = 0
    superseded: int = 0
    rejected: int = 0
    missed: int = 0
    missed_gc: int = 0
    missed_solver: int = 0
    missed_scheduling: int = 0
    queries: int = 0
    expired: int = 0
    too_large: int = 0
    busy: int = 0
    out_of_order: int = 0
    queries_busy: int = 0
    last_sequence: int = 0
    last_target_ns: int = 0

    def clear(self) -> None:
        """Every count back to 0 (in place: holders of this object see the new start)."""
        for name in self.__slots__:
            setattr(self, name, 0)

    def count_miss(self, cause: int) -> None:
        """Counts one answer that missed its deadline by ``cause`` (answer.MissCause; 0 = none)."""
        if cause == 0:
            return
        self.missed += 1
        if cause == 1:
            self.missed_gc += 1
        elif cause == 2:
            self.missed_solver += 1
        else:
            self.missed_scheduling += 1

    def count_rejection(self, status: int) -> None:
        """Counts one target answered with an ErrorReply of ``status`` (a WireStatus)."""
        self.rejected += 1
        if status == WireStatus.TOO_LARGE:
            self.too_large += 1
        elif status == WireStatus.BUSY:
            self.busy += 1
        elif status == WireStatus.SUPERSEDED:
            self.out_of_order += 1


class StreamStats:
    """One robot's stream figures: its counters and the windows of its answers' receive-to-publish
    time, age at publish and solve time (the compiled answer step records the last three).

    Args:
        window_s: Length of the percentile windows, s.
    """

    def __init__(self, window_s: float = 10.0) -> None:
        self._window_s = window_s
        self.counters = Counters()
        self.reset()

    def reset(self, now_ns: int | None = None) -> None:
        """Starts afresh: counters cleared in place, new windows (rebind compiled recorders)."""
        self.counters.clear()
        self.receive_to_publish = LatencyWindow(self._window_s, start_ns=now_ns)
        self.age = LatencyWindow(self._window_s, start_ns=now_ns)
        self.solve_time = LatencyWindow(self._window_s, start_ns=now_ns)
        self.next_rotate_ns = self.solve_time.next_rotate_ns  # the three move on together

    def rotate(self, now_ns: int) -> None:
        """Moves the windows on (called from the loop's tick, at least once per sub-window; the
        caller may skip the call before ``next_rotate_ns``)."""
        self.receive_to_publish.rotate(now_ns)
        self.age.rotate(now_ns)
        self.solve_time.rotate(now_ns)
        self.next_rotate_ns = self.solve_time.next_rotate_ns

    def window(self) -> tuple[Percentiles, Percentiles]:
        """(receive-to-publish, solve time) percentiles of the current window, us."""
        return self.receive_to_publish.window(), self.solve_time.window()

    def stats(self) -> dict:
        """Whole-run figures: counters, percentiles (us) and histograms of the latencies."""
        c = self.counters
        r2p, age, solve = self.receive_to_publish, self.age, self.solve_time
        return {
            "counters": {name: getattr(c, name) for name in c.__slots__ if name != "last_target_ns"},
            "receive_to_publish_us": r2p.total().as_dict(),
            "age_at_publish_us": age.total().as_dict(),
            "solve_time_us": solve.total().as_dict(),
            "histograms": {
                "receive_to_publish": r2p.total_histogram(),
                "age_at_publish": age.total_histogram(),
                "solve_time": solve.total_histogram(),
            },
        }


@dataclass(frozen=True, slots=True)
class LogLineInputs:
    """What the compact log line shows (one robot, one moment).

    Attributes:
        robot_id: The robot.
        uptime_s: Seconds since the server started.
        state_name: WireStatus name of the robot's state, e.g. "OK" or "STALE".
        counters: The robot's counters.
        receive_to_publish: Window percentiles, us.
        solve_time: Window percentiles, us.
        tick_lateness: Window percentiles of the shared loop, us.
    """

    robot_id: str
    uptime_s: float
    state_name: str
    counters: Counters
    receive_to_publish: Percentiles
    solve_time: Percentiles
    tick_lateness: Percentiles


def _pct(p: Percentiles) -> str:
    return f"{p.p50_us:.0f}/{p.p99_us:.0f}/{p.p999_us:.0f}/{p.max_us:.0f}"


def format_log_line(v: LogLineInputs) -> str:
    """One line, e.g. ``pdq[paper3] 12.0s OK rx=.. ans=.. sup=.. rej=.. miss=..(gc/solver/sched)
    r2p=p50/p99/p999/max us solve=.. tick=..``."""
    c = v.counters
    return (
        f"pdq[{v.robot_id}] {v.uptime_s:.1f}s {v.state_name} rx={c.received} "
        f"ans={c.answered} sup={c.superseded} rej={c.rejected} exp={c.expired} q={c.queries} "
        f"miss={c.missed}({c.missed_gc}/{c.missed_solver}/{c.missed_scheduling}) "
        f"us p50/p99/p999/max: r2p={_pct(v.receive_to_publish)} "
        f"solve={_pct(v.solve_time)} tick={_pct(v.tick_lateness)}"
    )
