"""The report folder: records, run info, markdown, files (pdqik.bench.paper.report)."""

from __future__ import annotations

import dataclasses
import json
import re

import pytest

from pdqik.bench.paper import report

REQUIRED_KEYS = (
    "algorithm",
    "sections",
    "path",
    "constraint",
    "frequency_hz",
    "tip_error_mm_mean",
    "tip_error_mm_max",
    "pitch_rad",
    "yaw_rad",
    "roll_rad",
    "sbs_eq14",
    "sbs_squared",
    "sbs_squared_without_first_step",
    "sbs_compared",
    "step_mm",
    "converged",
    "iterations_mean",
    "iterations_max",
    "evaluations_mean",
)


# ------------------------------------------------------------------ files
def test_result_records_have_the_required_keys_the_paper_row_and_null_for_nan(results):
    records = report.result_records(results)
    assert len(records) == len(results.summaries)
    for record in records:
        assert all(key in record for key in REQUIRED_KEYS)
    circle = next(
        r
        for r in records
        if (r["sections"], r["path"], r["algorithm"]) == (3, "circle", "sqp-dq")
        and r["constraint"] == "subtraction"
    )
    assert circle["paper"]["frequency_hz"] == 1230.0
    assert circle["paper"]["sbs_at_step"] == circle["paper"]["sbs"]  # the synthetic run: 0.01 mm
    assert circle["sbs_compared"] == "sbs_squared"
    dual = next(r for r in records if r["path"] == "dual_loop")
    assert dual["sbs_compared"] == "sbs_squared_without_first_step"
    four = next(r for r in records if r["sections"] == 4)
    assert four["tip_error_mm_max"] is None and four["paper"] is None


def test_the_paper_sbs_in_the_records_is_scaled_to_the_run_step(results):
    quick = dataclasses.replace(results, config=dataclasses.replace(results.config, step_mm=0.5))
    circle = next(r for r in report.result_records(quick) if r["paper"] and r["path"] == "circle")
    assert circle["step_mm"] == 0.5
    assert circle["paper"]["sbs_at_step"] == pytest.approx(circle["paper"]["sbs"] * 2500)


def test_write_report_writes_markdown_json_and_csv(results, tmp_path):
    written = report.write_report(results, tmp_path, plots=False)
    names = {p.name for p in written}
    assert names == {report.REPORT_NAME, report.JSON_NAME, report.INFO_NAME, report.CSV_NAME}
    text = (tmp_path / report.REPORT_NAME).read_text()
    for heading in (
        "## Table I",
        "## Table II",
        "## Table III",
        "## Table IV",
        "## Fig. 4 data",
        "## Targets",
        "## Choices",
        "### 4 sections",
    ):
        assert heading in text
    assert isinstance(json.loads((tmp_path / report.JSON_NAME).read_text()), list)
    assert (tmp_path / report.CSV_NAME).exists()  # no runs in this synthetic set: header only


def test_write_report_draws_the_plots_when_matplotlib_is_installed(results, tmp_path):
    pytest.importorskip("matplotlib")
    written = report.write_report(results, tmp_path, plots=True)
    stems = {p.stem for p in written if p.suffix in (".png", ".svg")}
    # no per-step data and no map in the synthetic set: only what the summaries allow
    assert stems == {
        "paths_3d_3_sections",
        "fig4_pdq_vs_ij",
        "ours_vs_paper_pdq_3_sections",
        "ours_vs_paper_ij_3_sections",
    }
    for stem in stems:
        assert (tmp_path / f"{stem}.png").stat().st_size > 10_000 and (tmp_path / f"{stem}.svg").is_file()


def test_the_report_of_a_real_run_has_every_section_and_links_every_figure_in_both_formats(tiny_report):
    written, out = tiny_report
    text = (out / report.REPORT_NAME).read_text()
    for heading in ("## Solve-time spikes", "## Raw data", "### Choice: SBS", "## Plots"):
        assert heading in text
    for png in (p for p in written if p.suffix == ".png"):
        assert f"]({png.name})" in text and f"]({png.stem}.svg)" in text
    assert (
        len([p for p in written if p.suffix == ".svg"])
        == len([p for p in written if p.suffix == ".png"])
        >= 8
    )


def test_the_report_names_its_command_commit_and_machine_and_no_internal_work_items(tiny_report, tiny_run):
    _written, out = tiny_report
    text = (out / report.REPORT_NAME).read_text()
    assert f"- Command: `{tiny_run.command}`" in text
    assert tiny_run.machine["git_commit"] in text and tiny_run.machine["processor"] in text
    assert not re.search(r"\bissues?\b", text, re.IGNORECASE)


def test_run_info_holds_the_command_and_the_fig3_maps(tiny_report, tiny_run):
    _written, out = tiny_report
    info = json.loads((out / report.INFO_NAME).read_text())
    assert info["command"] == tiny_run.command
    density = info["fig3_density"]
    assert len(density["feasible_orientations"]) == tiny_run.config.density.grid_points
    assert density["orientation_directions"] == 3 and density["orientation_cone_deg"] == 60.0
