"""Histogram percentiles, the sliding window, counters and the compact log line."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pdqik.server.runtime.errors import TelemetryError
from pdqik.server.runtime.telemetry import Counters, LatencyWindow, LogLineInputs, format_log_line

S = 1_000_000_000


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


def test_counts_over_thresholds_count_whole_buckets_above_each_threshold():
    w = LatencyWindow(10.0, start_ns=0)
    for v in (100, 1_500, 2_500, 6_000, 150_000, 2_000_000):
        w.record_ns(v)
    assert w.total_over((2.0, 5.0, 100.0, 1000.0)) == {"2": 4, "5": 3, "100": 2, "1000": 1}


def test_an_empty_window_reports_no_data():
    p = LatencyWindow(1.0).window()
    assert p.count == 0 and all(math.isnan(v) for v in (p.p50_us, p.p99_us, p.p999_us, p.max_us))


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


@pytest.mark.parametrize(
    "kwargs",
    [{"window_s": 0}, {"window_s": -1}, {"window_s": 1e5}, {"slots": 1}, {"slots": 2.5}, {"window_s": True}],
)
def test_invalid_windows_are_refused_naming_the_value(kwargs):
    with pytest.raises(TelemetryError) as info:
        LatencyWindow(**kwargs)
    name, value = next(iter(kwargs.items()))
    assert name in str(info.value) and repr(value) in str(info.value)


def test_log_line_shows_state_counters_causes_and_percentiles():
    c = Counters(
        received=10,
        answered=7,
        superseded=2,
        rejected=1,
        missed=3,
        missed_gc=1,
        missed_solver=0,
        missed_scheduling=2,
        queries=4,
    )
    w = LatencyWindow(1.0, start_ns=0)
    for v in (10_000, 20_000, 30_000):
        w.record_ns(v)
    line = format_log_line(LogLineInputs("arm1", 12.34, "OK", c, w.window(), w.window(), w.window()))
    assert line.startswith("pdq[arm1] 12.3s OK ")
    for part in ("rx=10", "ans=7", "sup=2", "rej=1", "q=4", "miss=3(1/0/2)", "r2p=20/30/30/30"):
        assert part in line
