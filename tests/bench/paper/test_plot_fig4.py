"""Fig. 4: PDQ vs the IJ baselines' bars, a DNC legend entry only when a run failed, the title
inside the figure (pdqik.bench.paper.plot_fig4)."""

from __future__ import annotations

import dataclasses

import pytest

from pdqik.bench.paper.plot_fig4 import SHOWN, fig4_figure
from pdqik.bench.paper.plotting import pyplot

LEGEND = ["PDQ", "IJ (pinv)", "IJ (DLS)", "SQP on HTM"]

pytest.importorskip("matplotlib")


def legend_labels(fig) -> list[str]:
    return [t.get_text() for t in fig.legends[0].get_texts()]


def assert_title_inside(fig) -> None:
    fig.canvas.draw()
    title = next(t for t in fig.texts if t.get_text() == fig.get_suptitle())
    box = title.get_window_extent()
    assert box.x0 >= 0 and box.x1 <= fig.bbox.width and box.y1 <= fig.bbox.height


def test_no_did_not_converge_entry_when_every_run_converged(results):
    fig = fig4_figure(results, (3,))
    assert legend_labels(fig) == LEGEND
    assert_title_inside(fig)  # one robot: the narrowest figure
    pyplot().close(fig)


def test_a_failed_run_is_hatched_and_named_in_the_legend(results):
    failed = dataclasses.replace(
        results,
        summaries=tuple(
            dataclasses.replace(s, converged=False, outcome="did not converge: 5 of 100 steps infeasible")
            if (s.path, s.algorithm) == ("square", "pinv-jacobian")
            else s
            for s in results.summaries
        ),
    )
    fig = fig4_figure(failed, (3,))
    assert legend_labels(fig) == [*LEGEND, "did not converge (DNC)"]
    hatched = [p for p in fig.axes[0].patches if p.get_hatch()]
    assert len(hatched) == 1
    assert [t.get_text() for t in fig.axes[0].texts] == ["DNC"]
    assert_title_inside(fig)
    pyplot().close(fig)


def test_four_robots_give_four_columns_of_two_panels(results, summary_factory):
    more = dataclasses.replace(
        results,
        summaries=results.summaries
        + tuple(
            summary_factory(n, p, v)
            for n in (4, 5, 6)
            for p in ("circle", "square", "spiral", "dual_loop")
            for v in SHOWN
        ),
    )
    fig = fig4_figure(more, (3, 4, 5, 6))
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[0].startswith("A1: 3 sections") and "D2: 6 sections, mean tip error / mm" in titles
    assert_title_inside(fig)
    pyplot().close(fig)
