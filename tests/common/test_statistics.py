"""Percentiles with empty input defined once, and the log-linear histogram (pdqik.common.statistics)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pdqik.common.errors import StatisticsError
from pdqik.common.statistics import (
    BUCKETS,
    EMPTY,
    MAX_TRACKED_NS,
    LatencyHistogram,
    bucket_index,
    bucket_middle_ns,
    format_us,
    histogram_exceedance,
    histogram_percentiles,
    percentiles,
)
from pdqik.server.runtime.telemetry import LatencyWindow

S = 1_000_000_000


def test_no_samples_is_no_data_with_nan_figures_and_null_in_json():
    for summary in (
        percentiles([]),
        percentiles(np.array([])),
        LatencyHistogram().percentiles(),
        histogram_percentiles([]),
    ):
        assert summary.count == 0 and math.isnan(summary.p50_us) and math.isnan(summary.max_us)
    assert EMPTY.as_dict() == {"p50": None, "p99": None, "p999": None, "max": None, "count": 0}
    assert json.loads(json.dumps(EMPTY.as_dict()))["p99"] is None
    assert format_us(None) == format_us(math.nan) == "n/a" and format_us(12.34) == "12"


def test_sample_percentiles_are_numpys_and_refuse_non_finite_samples():
    rng = np.random.default_rng(3)
    samples = rng.exponential(50.0, size=10_001)
    p = percentiles(samples)
    want = np.percentile(samples, [50, 99, 99.9])
    assert (p.p50_us, p.p99_us, p.p999_us) == tuple(float(v) for v in want)
    assert p.max_us == samples.max() and p.count == samples.size
    assert percentiles(iter([1.0, 2.0, 3.0])).p50_us == 2.0
    with pytest.raises(StatisticsError, match="1 of 3 samples are NaN or infinite"):
        percentiles([1.0, math.nan, 2.0])


def test_a_histogram_of_a_whole_run_matches_numpy_within_one_percent():
    rng = np.random.default_rng(5)
    samples = rng.lognormal(mean=10.0, sigma=1.0, size=30_000).astype(np.int64)
    h = LatencyHistogram()
    for v in samples.tolist():
        h.record_ns(v)
    p = h.percentiles()
    ref = np.percentile(samples, [50, 99, 99.9]) / 1000.0
    for got, want in zip((p.p50_us, p.p99_us, p.p999_us), ref, strict=True):
        assert got == pytest.approx(want, rel=0.01)
    assert h.count == samples.size and h.max_ns == samples.max()
    assert histogram_percentiles([h.sparse()]) == p


def test_buckets_are_exact_below_128_ns_and_within_1_in_128_above():
    for v in range(128):
        assert bucket_index(v) == v
        assert bucket_middle_ns(v) == v
    rng = np.random.default_rng(1)
    values = np.unique(np.concatenate([rng.integers(128, 10**10, 5000), 2 ** np.arange(7, 35)]))
    for v in values.tolist():
        i = bucket_index(v)
        assert 0 <= i < BUCKETS
        assert abs(bucket_middle_ns(i) - v) <= v / 128


def test_bucket_index_is_monotonic_and_clamps_out_of_range_values():
    values = [0, 1, 127, 128, 129, 255, 256, 1000, 10**6, 10**9, MAX_TRACKED_NS - 1]
    indices = [bucket_index(v) for v in values]
    assert indices == sorted(indices)
    assert bucket_index(-5) == 0
    assert bucket_index(MAX_TRACKED_NS * 4) == BUCKETS - 1


def test_pooled_histograms_give_the_percentiles_of_all_runs_together():
    rng = np.random.default_rng(11)
    runs = [rng.lognormal(mean=m, sigma=0.8, size=5_000).astype(np.int64) for m in (7.0, 9.0, 11.0)]
    windows = []
    for samples in runs:
        w = LatencyWindow(10.0, start_ns=0)
        for v in samples.tolist():
            w.record_ns(v)
        w.rotate(20 * S)  # half of them retired, as at the end of a long run
        windows.append(w)
    pooled = histogram_percentiles([w.total_histogram() for w in windows])
    everything = np.concatenate(runs)
    ref = np.percentile(everything, [50, 99, 99.9]) / 1000.0
    for got, want in zip((pooled.p50_us, pooled.p99_us, pooled.p999_us), ref, strict=True):
        assert got == pytest.approx(want, rel=0.01)
    assert pooled.count == everything.size and pooled.max_us == everything.max() / 1000.0
    one = histogram_percentiles([windows[1].total_histogram()])
    assert one == windows[1].total()


def test_the_exceedance_curve_falls_from_one_to_the_share_of_the_largest_bucket():
    w = LatencyWindow(10.0, start_ns=0)
    for v in [100] * 90 + [5_000] * 9 + [200_000]:
        w.record_ns(v)
    x, share = histogram_exceedance([w.total_histogram(), w.total_histogram()])
    assert list(share) == [1.0, pytest.approx(0.1), pytest.approx(0.01)]
    assert x[0] == 0.1 and x[1] == pytest.approx(5.0, rel=0.01) and x[2] == pytest.approx(200.0, rel=0.01)
    assert histogram_exceedance([])[0].size == 0


def test_a_malformed_histogram_is_refused_naming_its_shape():
    with pytest.raises(StatisticsError, match="2 buckets and 1 counts"):
        histogram_percentiles([{"bucket": [1, 2], "count": [5], "max_ns": 2}])
    with pytest.raises(StatisticsError, match="indices 0"):
        histogram_percentiles([{"bucket": [BUCKETS], "count": [1], "max_ns": 2}])
