"""Loop telemetry: latency percentiles over a sliding window, counters and the compact log line.

Percentiles come from a log-linear histogram of integer nanoseconds (HDR-style: 64
sub-buckets per power of two), so that recording a sample costs a bucket index and
two increments instead of a sort, and the p50/p99/p99.9 of a 10 s window at 1 kHz
are read in microseconds of CPU at the 10 Hz status rate. A value is reported as the
middle of its bucket: the error is at most 1/128 (0.8 %) of the value, and exact
below 128 ns; the maximum is tracked exactly.

The window is a ring of ``slots`` sub-windows; ``rotate`` (called from the loop's
tick) retires the oldest one into the whole-run totals, which are what a benchmark
reads at exit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pdqik.proto.values import PercentileValues

from .errors import TelemetryError

SUB_BITS = 6  # 64 sub-buckets per octave: <= 1/128 relative error at the bucket middle
MAX_TRACKED_NS = 1 << 36  # ~68.7 s; longer samples land in the last bucket (max stays exact)
_EXACT_BELOW = 1 << (SUB_BITS + 1)
BUCKETS = (((MAX_TRACKED_NS - 1).bit_length() - SUB_BITS - 1) << SUB_BITS) + _EXACT_BELOW
_LAST = BUCKETS - 1
QUANTILES = (0.5, 0.99, 0.999)
EMPTY = PercentileValues(0.0, 0.0, 0.0, 0.0, 0)


def bucket_index(value_ns: int) -> int:
    """Histogram bucket of a non-negative duration in ns (negative counts as 0)."""
    if value_ns < _EXACT_BELOW:
        return value_ns if value_ns > 0 else 0
    if value_ns >= MAX_TRACKED_NS:
        return _LAST
    shift = value_ns.bit_length() - SUB_BITS - 1
    return (shift << SUB_BITS) + (value_ns >> shift)


def bucket_middle_ns(index: int) -> float:
    """The value (ns) that stands for every sample in bucket ``index``."""
    if index < _EXACT_BELOW:
        return float(index)
    shift = (index >> SUB_BITS) - 1
    low = (index - (shift << SUB_BITS)) << shift
    return low + (1 << shift) / 2.0


_MIDDLES_NS = np.array([bucket_middle_ns(i) for i in range(BUCKETS)])


def summarize(counts: np.ndarray, max_ns: int) -> PercentileValues:
    """p50/p99/p99.9/max in us from bucket counts (nearest rank, bucket middles)."""
    total = int(counts.sum())
    if total == 0:
        return EMPTY
    cdf = np.cumsum(counts)
    ranks = [max(1, math.ceil(q * total)) for q in QUANTILES]
    idx = np.searchsorted(cdf, ranks, side="left")
    p50, p99, p999 = (min(float(_MIDDLES_NS[i]), float(max_ns)) / 1000.0 for i in idx)
    return PercentileValues(p50, p99, p999, max_ns / 1000.0, total)


def _pooled_counts(histograms: list[dict]) -> tuple[np.ndarray, int]:
    """Summed bucket counts and the largest maximum of sparse histograms.

    Raises:
        TelemetryError: a histogram is malformed (bucket and count lists differ in length,
            or a bucket index is outside 0..BUCKETS-1).
    """
    counts = np.zeros(BUCKETS, dtype=np.int64)
    max_ns = 0
    for h in histograms:
        buckets, n = h.get("bucket", []), h.get("count", [])
        if len(buckets) != len(n) or any(not 0 <= int(b) < BUCKETS for b in buckets):
            raise TelemetryError(f"histogram with {len(buckets)} buckets and {len(n)} counts "
                                 f"(indices 0..{BUCKETS - 1}); pass LatencyWindow.total_histogram()")
        np.add.at(counts, np.asarray(buckets, dtype=np.int64), np.asarray(n, dtype=np.int64))
        max_ns = max(max_ns, int(h.get("max_ns", 0)))
    return counts, max_ns


def histogram_percentiles(histograms: list[dict]) -> PercentileValues:
    """Percentiles (us) of the samples of several runs together, from their sparse
    histograms (LatencyWindow.total_histogram): pooled counts, not averaged percentiles.

    Raises:
        TelemetryError: a histogram is malformed.
    """
    return summarize(*_pooled_counts(histograms))


def histogram_exceedance(histograms: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """The share of the pooled samples at or above each occupied bucket: (values_us, share),
    for a plot of how many ticks are at least x late. Values are bucket middles.

    Raises:
        TelemetryError: a histogram is malformed.
    """
    counts, _ = _pooled_counts(histograms)
    total = counts.sum()
    if total == 0:
        return np.empty(0), np.empty(0)
    nonzero = np.flatnonzero(counts)
    at_or_above = np.cumsum(counts[::-1])[::-1][nonzero]
    return _MIDDLES_NS[nonzero] / 1000.0, at_or_above / total


class LatencyWindow:
    """One latency metric: a sliding window of ``window_s`` plus whole-run totals.

    Args:
        window_s: Length of the window, s, in (0, 3600].
        slots: Sub-windows the window is made of (the window moves in steps of
            window_s / slots), 2..1000.
        start_ns: time.monotonic_ns() at the start; None = the first rotate.
    """

    __slots__ = ("_slot_ns", "_slots", "_rows", "_window", "_retired", "_slot_max",
                 "_retired_max", "_cur", "_cur_row", "_next_rotate_ns")

    def __init__(self, window_s: float = 10.0, slots: int = 10, start_ns: int | None = None) -> None:
        if isinstance(window_s, bool) or not isinstance(window_s, (int, float)) \
                or not 0.0 < window_s <= 3600.0:
            raise TelemetryError(f"window_s = {window_s!r} is outside (0, 3600] s; "
                                 f"pass the percentile window in seconds, e.g. 10")
        if isinstance(slots, bool) or not isinstance(slots, int) or not 2 <= slots <= 1000:
            raise TelemetryError(f"slots = {slots!r} is outside 2..1000; e.g. 10")
        self._slot_ns = max(1, round(window_s * 1e9 / slots))
        self._slots = slots
        self._rows = np.zeros((slots, BUCKETS), dtype=np.int64)
        self._window = np.zeros(BUCKETS, dtype=np.int64)
        self._retired = np.zeros(BUCKETS, dtype=np.int64)
        self._slot_max = [0] * slots
        self._retired_max = 0
        self._cur = 0
        self._cur_row = self._rows[0]
        self._next_rotate_ns = None if start_ns is None else start_ns + self._slot_ns

    def record_ns(self, value_ns: int) -> None:
        """Adds one sample, ns (the hot path: a bucket index and two increments)."""
        i = bucket_index(value_ns)
        self._cur_row[i] += 1
        self._window[i] += 1
        if value_ns > self._slot_max[self._cur]:
            self._slot_max[self._cur] = value_ns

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
        self._retired_max = max(self._retired_max, self._slot_max[nxt])
        row[:] = 0
        self._slot_max[nxt] = 0
        self._cur, self._cur_row = nxt, row

    def window(self) -> PercentileValues:
        """Percentiles over the sliding window, us."""
        return summarize(self._window, max(self._slot_max))

    def _totals(self) -> tuple[np.ndarray, int]:
        """Bucket counts and the largest sample (ns) since start."""
        return self._retired + self._window, int(max(self._retired_max, *self._slot_max))

    def total(self) -> PercentileValues:
        """Percentiles over every sample since start, us."""
        return summarize(*self._totals())

    def total_histogram(self) -> dict:
        """Every sample since start as a sparse histogram (see histogram_percentiles):
        ``{"bucket": [index, ...], "count": [n, ...], "max_ns": largest sample}``."""
        counts, max_ns = self._totals()
        nonzero = np.flatnonzero(counts)
        return {"bucket": nonzero.tolist(), "count": counts[nonzero].tolist(), "max_ns": max_ns}

    def total_over(self, thresholds_us: tuple[float, ...]) -> dict[str, int]:
        """Samples since start above each threshold, keyed by the threshold in us.

        A count of late ticks is steadier than a p99 that lies at the knee of the
        distribution. Counted by whole buckets above the threshold's own bucket: samples up
        to 0.8 % above a threshold (in its bucket) are not counted.
        """
        counts, _ = self._totals()
        out = {}
        for t in thresholds_us:
            first = bucket_index(int(t * 1000)) + 1
            out[f"{t:g}"] = int(counts[first:].sum())
        return out


@dataclass(slots=True)
class Counters:
    """Target accounting of one robot since start (mutable: the loop increments it).

    Attributes:
        received: Targets taken from the transport (decodable or not).
        answered: Solutions published for streamed targets.
        superseded: Valid targets skipped for a newer one.
        rejected: Targets answered with an ErrorReply.
        missed: Answered targets whose solution was stamped after their deadline.
        missed_gc: Misses during which the garbage collector ran.
        missed_solver: Misses where the target was on time when its solve began.
        missed_scheduling: Misses where it was already late before its solve
            (queued behind other work, or the process was not scheduled).
        queries: One-shot solve and info queries answered.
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
    last_sequence: int = 0
    last_target_ns: int = 0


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
    receive_to_publish: PercentileValues
    solve_time: PercentileValues
    tick_lateness: PercentileValues


def _pct(p: PercentileValues) -> str:
    return f"{p.p50_us:.0f}/{p.p99_us:.0f}/{p.p999_us:.0f}/{p.max_us:.0f}"


def format_log_line(v: LogLineInputs) -> str:
    """One line, e.g. ``pdq[paper3] 12.0s OK rx=.. ans=.. sup=.. rej=.. miss=..(gc/solver/sched)
    r2p=p50/p99/p999/max us solve=.. tick=..``."""
    c = v.counters
    return (f"pdq[{v.robot_id}] {v.uptime_s:.1f}s {v.state_name} rx={c.received} "
            f"ans={c.answered} sup={c.superseded} rej={c.rejected} q={c.queries} "
            f"miss={c.missed}({c.missed_gc}/{c.missed_solver}/{c.missed_scheduling}) "
            f"us p50/p99/p999/max: r2p={_pct(v.receive_to_publish)} "
            f"solve={_pct(v.solve_time)} tick={_pct(v.tick_lateness)}")
