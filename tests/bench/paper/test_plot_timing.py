"""Solve-time trace and CDF per path (pdqik.bench.paper.plot_timing)."""

from __future__ import annotations

import numpy as np
import pytest

from pdqik.bench.paper.plan import PDQ, variants_for
from pdqik.bench.paper.plot_timing import CDF_POINTS, cdf_figure, cdf_points, trace_figure
from pdqik.bench.paper.plotting import pyplot
from pdqik.bench.paper.spikes import spike_mask

pytest.importorskip("matplotlib")


def test_cdf_points_run_from_the_fastest_to_the_slowest_step_on_valid_probabilities():
    rng = np.random.default_rng(4)
    times = rng.lognormal(1.0, 0.3, 200_000)
    times[::5000] = 1000.0  # the tail
    x, p = cdf_points(times)
    assert x[0] == times.min() and x[-1] == times.max() and x.size <= CDF_POINTS
    assert np.all(np.diff(x) >= 0) and np.all(np.diff(p) > 0) and p[0] > 0 and p[-1] < 1
    # each point is the empirical CDF: the share of steps at most x, to within one step
    for xi, pi in zip(x[::200], p[::200], strict=True):
        assert abs(np.mean(times <= xi) - pi) <= 1.0 / times.size + 1e-12 or xi == 1000.0


def test_the_trace_circles_exactly_the_spikes_of_the_first_repetition(tiny_run):
    fig = trace_figure(tiny_run)
    names = [k[1] for k in tiny_run.groups if k[2:] == PDQ]
    assert [ax.get_title().split(":")[0] for ax in fig.axes if ax.get_visible()] == names
    first = tiny_run.groups[(3, names[0], *PDQ)].timed_runs()[0][0]
    dots, circles = fig.axes[0].lines
    np.testing.assert_array_equal(dots.get_ydata(), first)
    np.testing.assert_array_equal(circles.get_ydata(), first[spike_mask(first)])
    pyplot().close(fig)


def test_the_cdf_has_one_curve_per_variant_with_its_percentiles_in_the_legend(tiny_run):
    fig = cdf_figure(tiny_run)
    circle = fig.axes[0]
    labels = [t.get_text() for t in circle.get_legend().get_texts()]
    assert len(labels) == len(variants_for("circle")) and labels[0].startswith("PDQ: p50 ")
    assert circle.get_yscale() == "logit" and circle.get_xscale() == "log"
    pyplot().close(fig)


def test_no_per_step_data_no_timing_figures(results):
    assert trace_figure(results) is None and cdf_figure(results) is None
