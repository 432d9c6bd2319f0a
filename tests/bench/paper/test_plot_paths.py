"""The paths in 3D with sampled backbones (pdqik.bench.paper.plot_paths)."""

from __future__ import annotations

import pytest

from pdqik.bench.paper.plan import PLAN_PATHS
from pdqik.bench.paper.plot_paths import path_colour, paths_figure
from pdqik.bench.paper.plotting import pyplot

pytest.importorskip("matplotlib")


def test_one_3d_panel_per_path_with_its_outcome_and_backbones(tiny_run):
    fig = paths_figure(tiny_run, 3)
    drawn = [p for p in PLAN_PATHS if (3, p) in tiny_run.path_points]
    assert [ax.get_title().split("\n")[0] for ax in fig.axes] == drawn
    assert all(ax.name == "3d" for ax in fig.axes)
    assert "PDQ: converged" in fig.axes[0].get_title()
    backbones = tiny_run.backbones[(3, "circle", "sqp-dq", "subtraction")]
    assert len(fig.axes[0].lines) == 1 + 3 * len(backbones)  # the path, then 3 arcs per sample
    pyplot().close(fig)


def test_primitive_paths_are_orange_and_complex_ones_black_as_in_the_paper():
    assert path_colour("circle") == "tab:orange" and path_colour("complex_aim_at_L") == "black"
