"""Solve-time spikes: how often, how far apart, and what the same steps take elsewhere
(pdqik.bench.paper.spikes)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pdqik.bench.paper import spikes


def periodic_run(rng, steps: int, every: int, spike_us: float, offset: int = 0) -> np.ndarray:
    """Steps of about 3 us with a spike of ``spike_us`` every ``every`` steps."""
    times = rng.uniform(2.5, 3.5, steps)
    times[offset::every] = spike_us
    return times


def test_periodic_spikes_are_counted_and_their_interval_is_the_period():
    rng = np.random.default_rng(1)
    times = periodic_run(rng, 10_000, every=1000, spike_us=120.0, offset=500)
    wall_s = times.sum() * 1e-6  # a loop with no overhead of its own
    stats = spikes.spike_stats([(times, wall_s)])
    assert (stats.runs, stats.steps, stats.spikes) == (1, 10_000, 10)
    assert stats.per_1000_steps == pytest.approx(1.0)
    period_ms = (999 * 3.0 + 120.0) * 1e-3  # 999 ordinary steps and one spike
    assert stats.interval_ms == pytest.approx(period_ms, rel=0.01)
    assert stats.max_us == 120.0
    assert stats.time_share == pytest.approx(10 * 120.0 / times.sum())
    assert math.isnan(stats.elsewhere_us)  # one run: no other run to compare with


def test_the_same_steps_in_the_other_runs_show_the_solve_was_not_slow():
    rng = np.random.default_rng(2)
    first = periodic_run(rng, 2000, every=400, spike_us=900.0, offset=10)
    second = periodic_run(rng, 2000, every=400, spike_us=900.0, offset=210)
    stats = spikes.spike_stats([(first, 1.0), (second, 1.0)])
    assert stats.spikes == 10 and 2.5 <= stats.elsewhere_us <= 3.5


def test_the_run_clock_spreads_the_loop_overhead_evenly():
    times = np.array([1.0, 1.0, 2.0])
    np.testing.assert_allclose(spikes.run_clock_ms(times, wall_s=8e-6), [0.0, 2e-3, 4e-3])


def test_runs_without_steps_are_left_out_and_no_steps_give_nan():
    empty = spikes.spike_stats([(np.zeros(0), 1.0)])
    assert (empty.runs, empty.steps, empty.spikes) == (0, 0, 0)
    assert math.isnan(empty.per_1000_steps) and math.isnan(empty.max_us)
    assert spikes.spike_mask(np.zeros(0)).size == 0
