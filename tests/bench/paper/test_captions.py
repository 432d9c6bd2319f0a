"""Each figure under its caption, PNG shown and SVG linked (pdqik.bench.paper.captions)."""

from __future__ import annotations

from pathlib import Path

from pdqik.bench.paper.captions import CAPTIONS, caption, plots_section

STEMS = (
    "paths_3d_3_sections",
    "fig4_pdq_vs_ij",
    "fig4_pdq_vs_ij_7_to_12",
    "fig3_density",
    "ours_vs_paper_pdq_3_sections",
    "solve_time_trace_3_sections",
    "solve_time_cdf_3_sections",
    "errors_along_path_3_sections",
)


def test_every_figure_the_plots_draw_has_a_caption():
    for stem in STEMS:
        assert len(caption(stem)) > 60, stem
    assert caption("unknown") == ""
    assert len({prefix for prefix, _ in CAPTIONS}) == len(CAPTIONS)


def test_the_section_shows_each_png_and_links_its_svg():
    files = [Path(f"/out/{stem}.{suffix}") for stem in STEMS[:2] for suffix in ("png", "svg")]
    text = "\n".join(plots_section(files))
    assert "![paths_3d_3_sections](paths_3d_3_sections.png) ([SVG](paths_3d_3_sections.svg))" in text
    assert text.count("![") == 2 and caption("fig4_pdq_vs_ij") in text
    assert plots_section([]) == []
