"""Histogram percentiles, the sliding window, counters and the compact log line."""

from __future__ import annotations

import numpy as np
import pytest

from pdqik.server.errors import TelemetryError
from pdqik.server.telemetry import (
    BUCKETS,
    MAX_TRACKED_NS,
    Counters,
    LatencyWindow,
    LogLineInputs,
    bucket_index,
    bucket_middle_ns,
    format_log_line,
    histogram_exceedance,
    histogram_percentiles,
)

S = 1_000_000_000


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


def test_window_percentiles_match_numpy_within_one_percent_and_max_is_exact():
    rng = np.random.default_rng(7)
    samples = rng.lognormal(mean=11.0, sigma=0.6, size=20_000).astype(np.int64)  # ~60 us
    w = LatencyWindow(10.0, start_ns=0)
    for v in samples.tolist():
        w.record_ns(v)
    p = w.window()
    ref = np.percentile(samples, [50, 99, 99.9]) / 1000.0
    for got, want in zip((p.p50_us, p.p99_us, p.p999_us), ref, strict=True):
        assert got == pytest.approx(want, rel=0.01)
    assert p.max_us == samples.max() / 1000.0
    assert p.count == samples.size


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


def test_counts_over_thresholds_count_whole_buckets_above_each_threshold():
    w = LatencyWindow(10.0, start_ns=0)
    for v in (100, 1_500, 2_500, 6_000, 150_000, 2_000_000):
        w.record_ns(v)
    assert w.total_over((2.0, 5.0, 100.0, 1000.0)) == {"2": 4, "5": 3, "100": 2, "1000": 1}


def test_the_exceedance_curve_falls_from_one_to_the_share_of_the_largest_bucket():
    w = LatencyWindow(10.0, start_ns=0)
    for v in [100] * 90 + [5_000] * 9 + [200_000]:
        w.record_ns(v)
    x, share = histogram_exceedance([w.total_histogram(), w.total_histogram()])
    assert list(share) == [1.0, pytest.approx(0.1), pytest.approx(0.01)]
    assert x[0] == 0.1 and x[1] == pytest.approx(5.0, rel=0.01) and x[2] == pytest.approx(200.0, rel=0.01)
    assert histogram_exceedance([])[0].size == 0


def test_a_malformed_histogram_is_refused_naming_its_shape():
    with pytest.raises(TelemetryError, match="2 buckets and 1 counts"):
        histogram_percentiles([{"bucket": [1, 2], "count": [5], "max_ns": 2}])
    with pytest.raises(TelemetryError, match="indices 0"):
        histogram_percentiles([{"bucket": [BUCKETS], "count": [1], "max_ns": 2}])


def test_an_empty_window_reports_zeros():
    p = LatencyWindow(1.0).window()
    assert (p.p50_us, p.p99_us, p.p999_us, p.max_us, p.count) == (0.0, 0.0, 0.0, 0.0, 0)


def test_old_samples_leave_the_window_but_stay_in_the_totals():
    w = LatencyWindow(window_s=1.0, slots=4, start_ns=0)
    w.record_ns(900_000)  # a 900 us outlier at t = 0
    for t in range(1, 8):  # 7 quarter-second steps later, 1.75 s: the outlier left the window
        w.rotate(t * S // 4)
        w.record_ns(10_000)
    window, total = w.window(), w.total()
    assert window.max_us == 10.0
    assert window.count == 4  # one sample in each of the 4 slots: the current and 3 before
    assert total.max_us == 900.0
    assert total.count == 8


def test_a_long_idle_gap_retires_everything_once():
    w = LatencyWindow(window_s=1.0, slots=10, start_ns=0)
    w.record_ns(5_000)
    w.rotate(3600 * S)
    assert w.window().count == 0
    assert w.total().count == 1


def test_the_first_rotate_starts_the_clock_when_no_start_was_given():
    w = LatencyWindow(window_s=1.0, slots=2)
    w.record_ns(1_000)
    w.rotate(10 * S)  # starts the slot clock; retires nothing
    assert w.window().count == 1


@pytest.mark.parametrize("kwargs", [{"window_s": 0}, {"window_s": -1}, {"window_s": 1e5},
                                    {"slots": 1}, {"slots": 2.5}, {"window_s": True}])
def test_invalid_windows_are_refused_naming_the_value(kwargs):
    with pytest.raises(TelemetryError) as info:
        LatencyWindow(**kwargs)
    name, value = next(iter(kwargs.items()))
    assert name in str(info.value) and repr(value) in str(info.value)


def test_log_line_shows_state_counters_causes_and_percentiles():
    c = Counters(received=10, answered=7, superseded=2, rejected=1, missed=3, missed_gc=1,
                 missed_solver=0, missed_scheduling=2, queries=4)
    w = LatencyWindow(1.0, start_ns=0)
    for v in (10_000, 20_000, 30_000):
        w.record_ns(v)
    line = format_log_line(LogLineInputs("arm1", 12.34, "OK", c, w.window(), w.window(), w.window()))
    assert line.startswith("pdq[arm1] 12.3s OK ")
    for part in ("rx=10", "ans=7", "sup=2", "rej=1", "q=4", "miss=3(1/0/2)", "r2p=20/30/30/30"):
        assert part in line
