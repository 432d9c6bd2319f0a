"""What the plots share: PNG and SVG of each figure, tick labels, ratio labels
(pdqik.bench.paper.plotting)."""

from __future__ import annotations

import numpy as np
import pytest

from pdqik.bench.paper import plotting

pytest.importorskip("matplotlib")


def test_save_figure_writes_png_and_an_undated_svg_and_closes_the_figure(tmp_path):
    plt = plotting.pyplot()
    fig, ax = plt.subplots(layout="constrained")
    ax.plot(np.arange(50_000), np.random.default_rng(0).random(50_000), ".", rasterized=True)
    written = plotting.save_figure(fig, tmp_path, "trace")
    assert [p.name for p in written] == ["trace.png", "trace.svg"]
    svg = (tmp_path / "trace.svg").read_text()
    assert "<dc:date>" not in svg and "<image" in svg  # the dense points are one embedded image
    assert (tmp_path / "trace.svg").stat().st_size < 2_000_000
    assert not plt.fignum_exists(fig.number)


def test_plain_log_ticks_label_plain_numbers_and_thin_out_over_many_decades():
    plt = plotting.pyplot()
    fig, (narrow, wide) = plt.subplots(1, 2)
    narrow.plot([3.0, 80.0], [0, 1])
    wide.plot([3.0, 50_000.0], [0, 1])
    for ax in (narrow, wide):
        ax.set_xscale("log")
        plotting.plain_log_ticks(ax.xaxis)
    fig.canvas.draw()
    labels = [t.get_text() for t in narrow.get_xticklabels() if t.get_text()]
    assert "5" in labels and "10" in labels and "50" in labels
    wide_labels = [t.get_text() for t in wide.get_xticklabels() if t.get_text()]
    assert "20" not in wide_labels and "10000" in wide_labels
    plt.close(fig)


@pytest.mark.parametrize(
    "value, text",
    [(2143.4, "x2143"), (240.0, "x240"), (1.34, "x1.3"), (0.77, "x0.77"), (2e-6, "x2e-06"), (3e7, "x3e+07")],
)
def test_ratio_labels_stay_short(value, text):
    assert plotting.ratio_label(value) == text
