"""Our values beside the paper's, as bars (pdqik.bench.paper.plot_paper)."""

from __future__ import annotations

import dataclasses

import pytest

from pdqik.bench.paper import reference as ref
from pdqik.bench.paper.plan import IJ, PDQ
from pdqik.bench.paper.plot_paper import _pairs, paper_figure
from pdqik.bench.paper.plotting import pyplot

pytest.importorskip("matplotlib")


def test_sbs_pairs_are_the_compared_form_against_the_paper_scaled_to_the_step(results):
    quick = dataclasses.replace(results, config=dataclasses.replace(results.config, step_mm=0.5))
    pairs = {path: (ours, paper) for path, ours, paper in _pairs(quick, PDQ, "sbs")}
    assert list(pairs) == [*ref.PAPER_PATH_ORDER, "complex"]
    assert pairs["circle"] == (2e-6, pytest.approx(7.53e-7 * 2500))  # sbs_squared
    assert pairs["dual_loop"][0] == 1e-6  # sbs_squared_without_first_step
    assert pairs["complex"][1] == pytest.approx(ref.TABLE_III["complex"].sbs * 2500)


def test_each_panel_pairs_our_bar_with_the_paper_and_prints_the_ratio(results):
    fig = paper_figure(results, IJ)
    frequency = fig.axes[0]
    assert len(frequency.patches) == 2 * 4  # ours and the paper's for the four paths
    assert frequency.texts[0].get_text() == f"x{2e5 / ref.TABLE_II['circle'].frequency_hz:.0f}"
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["ours", "paper"]
    pyplot().close(fig)


def test_without_the_paper_robot_there_is_no_figure(results):
    four_only = dataclasses.replace(results, summaries=tuple(s for s in results.summaries if s.sections == 4))
    assert paper_figure(four_only, PDQ) is None
