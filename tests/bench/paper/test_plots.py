"""Every plot of a run, each as PNG and SVG (pdqik.bench.paper.plots)."""

from __future__ import annotations

import pytest

pytest.importorskip("matplotlib")


def test_a_run_with_per_step_data_and_a_map_gets_every_figure_in_both_formats(tiny_report):
    # write_report draws with plots.plot_all and lists its files first, in its order
    written = [p for p in tiny_report[0] if p.suffix in (".png", ".svg")]
    stems = [p.stem for p in written if p.suffix == ".png"]
    assert stems == [
        "paths_3d_3_sections",
        "fig4_pdq_vs_ij",
        "fig3_density",
        "ours_vs_paper_pdq_3_sections",
        "ours_vs_paper_ij_3_sections",
        "solve_time_trace_3_sections",
        "solve_time_cdf_3_sections",
        "errors_along_path_3_sections",
    ]
    assert sorted(p.stem for p in written if p.suffix == ".svg") == sorted(stems)
    assert all(p.stat().st_size > 5_000 for p in written)
