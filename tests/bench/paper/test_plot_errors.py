"""Tip and orientation error along each path (pdqik.bench.paper.plot_errors)."""

from __future__ import annotations

import numpy as np
import pytest

from pdqik.bench.paper.plan import PDQ, variants_for
from pdqik.bench.paper.plot_errors import errors_figure
from pdqik.bench.paper.plotting import pyplot

pytest.importorskip("matplotlib")


def test_every_step_of_every_variant_is_drawn_with_the_threshold(tiny_run):
    fig = errors_figure(tiny_run)
    paths = sorted({k[1] for k in tiny_run.groups})
    assert len(fig.axes) == 2 * len(paths)
    tip_panel, orientation_panel = fig.axes[0], fig.axes[1]  # the circle's row
    circle = tiny_run.groups[(3, "circle", *PDQ)].first
    pdq_tip = tip_panel.lines[0].get_ydata()
    np.testing.assert_array_equal(pdq_tip, circle["tip_error_mm"])
    np.testing.assert_array_equal(
        orientation_panel.lines[0].get_ydata(), circle["orientation_error_rad"].max(axis=1)
    )
    assert len(tip_panel.lines) == len(variants_for("circle")) + 1  # every variant and the threshold
    assert tip_panel.lines[-1].get_ydata()[0] == tiny_run.config.evaluation.feasible_tip_mm
    pyplot().close(fig)


def test_no_per_step_data_no_figure(results):
    assert errors_figure(results) is None
