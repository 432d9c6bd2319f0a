"""Latency statistics shared by the server, the clients and the benchmarks: one percentile
summary, with empty input defined once, and one log-linear histogram.

* ``percentiles(samples_us)`` summarises samples in µs (numpy's linear interpolation).
* ``LatencyHistogram`` records integer nanoseconds at constant cost per sample (HDR-style:
  64 sub-buckets per power of two, so that a value is reported as the middle of its bucket
  with at most 1/128 = 0.8 % error, exact below 128 ns; the maximum is kept exactly). Whole
  runs are summarised from histograms, never from the last N samples.

**Empty input** gives ``EMPTY``: every figure NaN and ``count`` 0 ("no data", never a 0 µs
latency). ``Percentiles.as_dict()`` writes NaN figures as None (JSON ``null``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from pdqik.common.errors import StatisticsError

QUANTILES = (0.5, 0.99, 0.999)
SUB_BITS = 6  # 64 sub-buckets per octave: <= 1/128 relative error at the bucket middle
MAX_TRACKED_NS = 1 << 36  # ~68.7 s; longer samples land in the last bucket (max stays exact)
_EXACT_BELOW = 1 << (SUB_BITS + 1)
BUCKETS = (((MAX_TRACKED_NS - 1).bit_length() - SUB_BITS - 1) << SUB_BITS) + _EXACT_BELOW
_LAST = BUCKETS - 1


@dataclass(frozen=True, slots=True)
class Percentiles:
    """A latency summary, all figures in µs (the shape of the wire's Percentiles message).

    Attributes:
        p50_us: Median, µs.
        p99_us: 99th percentile, µs.
        p999_us: 99.9th percentile, µs.
        max_us: Largest sample, µs.
        count: Number of samples; 0 means no data, and then every figure is NaN.
    """

    p50_us: float
    p99_us: float
    p999_us: float
    max_us: float
    count: int

    def as_dict(self) -> dict[str, float | int | None]:
        """``{"p50", "p99", "p999", "max", "count"}`` for JSON reports (µs; None where NaN)."""

        def num(v: float) -> float | None:
            return None if math.isnan(v) else v

        return {
            "p50": num(self.p50_us),
            "p99": num(self.p99_us),
            "p999": num(self.p999_us),
            "max": num(self.max_us),
            "count": self.count,
        }


#: The summary of no samples.
EMPTY = Percentiles(math.nan, math.nan, math.nan, math.nan, 0)


def percentiles(samples_us: Iterable[float] | np.ndarray) -> Percentiles:
    """p50/p99/p99.9/max and count of samples in µs; EMPTY when there are none.

    Raises:
        StatisticsError: a sample is NaN or infinite (a timer read wrongly).
    """
    a = np.asarray(samples_us if isinstance(samples_us, np.ndarray) else list(samples_us), dtype=float)
    a = a.ravel()
    if a.size == 0:
        return EMPTY
    if not np.all(np.isfinite(a)):
        raise StatisticsError(
            f"{int(np.sum(~np.isfinite(a)))} of {a.size} samples are NaN or infinite; "
            "pass finite latencies in µs"
        )
    p50, p99, p999 = np.percentile(a, [100 * q for q in QUANTILES])
    return Percentiles(float(p50), float(p99), float(p999), float(a.max()), int(a.size))


def format_us(value: float | None, spec: str = ".0f") -> str:
    """A figure for a text line: ``"n/a"`` for no data (None or NaN)."""
    if value is None or math.isnan(value):
        return "n/a"
    return format(value, spec)


# -- the log-linear histogram ---------------------------------------------------------------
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


def summarize(counts: np.ndarray, max_ns: int) -> Percentiles:
    """Percentiles (µs) from bucket counts: nearest rank, bucket middles; EMPTY for no samples."""
    total = int(counts.sum())
    if total == 0:
        return EMPTY
    cdf = np.cumsum(counts)
    ranks = [max(1, math.ceil(q * total)) for q in QUANTILES]
    idx = np.searchsorted(cdf, ranks, side="left")
    p50, p99, p999 = (min(float(_MIDDLES_NS[i]), float(max_ns)) / 1000.0 for i in idx)
    return Percentiles(p50, p99, p999, max_ns / 1000.0, total)


def sparse(counts: np.ndarray, max_ns: int) -> dict:
    """Bucket counts as ``{"bucket": [index, ...], "count": [n, ...], "max_ns": largest}``."""
    nonzero = np.flatnonzero(counts)
    return {"bucket": nonzero.tolist(), "count": counts[nonzero].tolist(), "max_ns": int(max_ns)}


def pooled_counts(histograms: Iterable[dict]) -> tuple[np.ndarray, int]:
    """Summed bucket counts and the largest maximum of sparse histograms.

    Raises:
        StatisticsError: a histogram is malformed (bucket and count lists differ in length,
            or a bucket index is outside 0..BUCKETS-1).
    """
    counts = np.zeros(BUCKETS, dtype=np.int64)
    max_ns = 0
    for h in histograms:
        buckets, n = h.get("bucket", []), h.get("count", [])
        if len(buckets) != len(n) or any(not 0 <= int(b) < BUCKETS for b in buckets):
            raise StatisticsError(
                f"histogram with {len(buckets)} buckets and {len(n)} counts "
                f"(indices 0..{BUCKETS - 1}); pass LatencyHistogram.sparse()"
            )
        np.add.at(counts, np.asarray(buckets, dtype=np.int64), np.asarray(n, dtype=np.int64))
        max_ns = max(max_ns, int(h.get("max_ns", 0)))
    return counts, max_ns


def histogram_percentiles(histograms: Iterable[dict]) -> Percentiles:
    """Percentiles (µs) of several runs' samples together, from their sparse histograms:
    pooled counts, not averaged percentiles.

    Raises:
        StatisticsError: a histogram is malformed.
    """
    return summarize(*pooled_counts(histograms))


def histogram_exceedance(histograms: Iterable[dict]) -> tuple[np.ndarray, np.ndarray]:
    """The share of the pooled samples at or above each occupied bucket: (values_us, share),
    for a plot of how many samples are at least x. Values are bucket middles.

    Raises:
        StatisticsError: a histogram is malformed.
    """
    counts, _ = pooled_counts(histograms)
    total = counts.sum()
    if total == 0:
        return np.empty(0), np.empty(0)
    nonzero = np.flatnonzero(counts)
    at_or_above = np.cumsum(counts[::-1])[::-1][nonzero]
    return _MIDDLES_NS[nonzero] / 1000.0, at_or_above / total


def count_over(counts: np.ndarray, thresholds_us: tuple[float, ...]) -> dict[str, int]:
    """Samples above each threshold, keyed by the threshold in µs ("2", "5", ...).

    Counted by whole buckets above the threshold's own bucket: samples up to 0.8 % above a
    threshold (in its bucket) are not counted.
    """
    out = {}
    for t in thresholds_us:
        first = bucket_index(int(t * 1000)) + 1
        out[f"{t:g}"] = int(counts[first:].sum())
    return out


class LatencyHistogram:
    """Every sample of a run, at constant memory (BUCKETS counters) and cost per sample.

    Not thread-safe: one writer; a reader on another thread takes ``snapshot()`` under the
    writer's lock if it has one.
    """

    __slots__ = ("_counts", "_max_ns")

    def __init__(self) -> None:
        self._counts = np.zeros(BUCKETS, dtype=np.int64)
        self._max_ns = 0

    def record_ns(self, value_ns: int) -> None:
        """Adds one sample, ns."""
        self._counts[bucket_index(value_ns)] += 1
        self._max_ns = max(self._max_ns, value_ns)

    @property
    def count(self) -> int:
        """Samples recorded."""
        return int(self._counts.sum())

    @property
    def max_ns(self) -> int:
        """The largest sample, ns (0 when empty)."""
        return self._max_ns

    def percentiles(self) -> Percentiles:
        """Percentiles of every sample, µs."""
        return summarize(self._counts, self._max_ns)

    def sparse(self) -> dict:
        """Every sample as a sparse histogram (see histogram_percentiles)."""
        return sparse(self._counts, self._max_ns)

    def count_over(self, thresholds_us: tuple[float, ...]) -> dict[str, int]:
        """Samples above each threshold (see the module function)."""
        return count_over(self._counts, thresholds_us)
