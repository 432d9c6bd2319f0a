"""The paper's transcribed values and the report folder (paper_reference, report_tables, report)."""

from __future__ import annotations

import json
import math

import pytest

from pdqik.bench.paper import reference as ref
from pdqik.bench.paper import report
from pdqik.bench.paper import tables as rt
from pdqik.bench.paper.evaluation import Summary
from pdqik.bench.paper.plan import DIV, IJ, PDQ, PLAN_PATHS, PaperConfig, PaperResults, variants_for

REQUIRED_KEYS = (
    "method",
    "sections",
    "path",
    "constraint",
    "frequency_hz",
    "tip_error_mm_mean",
    "tip_error_mm_max",
    "pitch_rad",
    "yaw_rad",
    "roll_rad",
    "sbs",
    "converged",
)
METRICS = ("frequency_hz", "tip_error_mm", "pitch_rad", "yaw_rad", "roll_rad", "sbs")


# ------------------------------------------------------------------ transcription
@pytest.mark.parametrize(
    "name, table, misprints",
    [
        ("Table I", ref.TABLE_I, ()),
        # Table II's printed roll mean (8.75e-7) is not the mean of its rows (2.19e-7).
        ("Table II", ref.TABLE_II, ("roll_rad",)),
    ],
)
def test_mean_rows_are_the_mean_of_the_four_paths_as_printed(name, table, misprints):
    for metric in METRICS:
        values = [getattr(table[p], metric) for p in ref.PAPER_PATH_ORDER]
        mean = sum(values) / 4
        printed = getattr(table[ref.MEAN], metric)
        if metric in misprints:
            assert printed != pytest.approx(mean, rel=0.02), f"{name} {metric} is no longer a misprint"
        else:
            assert printed == pytest.approx(mean, rel=0.02), f"{name} {metric}"


def test_table_iv_subtraction_rows_repeat_table_i_except_the_circle_roll_misprint():
    for path, row in ref.TABLE_IV["subtraction"].items():
        for metric in METRICS:
            if (path, metric) == ("circle", "roll_rad"):
                assert row.roll_rad == 4.42e-5 and ref.TABLE_I["circle"].roll_rad == 4.42e-8
            else:
                assert getattr(row, metric) == getattr(ref.TABLE_I[path], metric)


def test_table_iv_frequency_change_follows_from_its_frequencies():
    for path, change in ref.TABLE_IV_FREQUENCY_CHANGE_PERCENT.items():
        sub = ref.TABLE_IV["subtraction"][path].frequency_hz
        div = ref.TABLE_IV["division"][path].frequency_hz
        assert round(100 * (div - sub) / sub) == change


def test_fig4_has_no_invented_bar_values_and_the_paper_ratio_is_about_ten():
    assert ref.FIG4_VALUES_GIVEN is False
    assert pytest.approx(1220 / 123) == ref.PAPER_PDQ_IJ_FREQUENCY_RATIO
    assert ref.table_for("pdq") is ref.TABLE_I and ref.table_for("ij") is ref.TABLE_II
    assert ref.table_for("pdq", "division") is ref.TABLE_IV["division"]


# ------------------------------------------------------------------ a synthetic result set
def summary(n: int, path: str, variant: tuple[str, str], **changes) -> Summary:
    values = dict(
        method=variant[0],
        constraint=variant[1],
        sections=n,
        path=path,
        repetitions=2,
        steps=100,
        completed=True,
        converged=True,
        infeasible_steps=0,
        first_infeasible_step=-1,
        outcome="converged",
        seconds_total=0.01,
        frequency_hz=2e5,
        frequency_hz_min=1.5e5,
        frequency_hz_max=2.5e5,
        step_us_p50=4.0,
        step_us_p99=9.0,
        step_us_max=50.0,
        tip_error_mm_mean=1e-6,
        tip_error_mm_max=2e-6,
        pitch_rad=1e-10,
        yaw_rad=2e-10,
        roll_rad=3e-10,
        orientation_rad_max=1e-9,
        sbs=1e-3,
        sbs_along_path=9e-4,
        iterations_mean=2.0,
    )
    values.update(changes)
    return Summary(**values)


@pytest.fixture()
def results() -> PaperResults:
    summaries = [
        summary(3, p, v, frequency_hz=1e5 if v == DIV else 2e5) for p in PLAN_PATHS for v in variants_for(p)
    ]
    summaries.append(summary(4, "circle", PDQ, tip_error_mm_max=math.nan))
    config = PaperConfig(sections=(3, 4), density=None, label="quick")
    machine = {
        "platform": "test",
        "python": "3",
        "cpus": 2,
        "git": "abc",
        "load_average_start": 1.0,
        "load_average_end": 1.5,
    }
    return PaperResults(
        config, (), tuple(summaries), {}, {}, None, {3: 0.1, 4: 0.2}, {3: "key3", 4: "key4"}, 1.0, machine
    )


def rows_of(markdown: str) -> list[list[str]]:
    return [[c.strip() for c in line.strip("|").split("|")] for line in markdown.splitlines()[2:]]


def test_table_i_has_ours_paper_and_ratio_rows_for_every_path_and_the_mean(results):
    rows = rows_of(rt.paper_table(results, PDQ, ref.TABLE_I))
    assert [(r[0], r[1]) for r in rows] == [
        (p, s) for p in (*ref.PAPER_PATH_ORDER, ref.MEAN) for s in (rt.OURS, rt.PAPER, rt.RATIO)
    ]
    circle_ratio = rows[2]
    assert float(circle_ratio[2]) == pytest.approx(2e5 / 1230, rel=5e-3)  # frequency, printed to 3 digits
    assert float(circle_ratio[3]) == pytest.approx(1e-6 / 1.77e-5, rel=5e-3)  # tip error


def test_table_iv_shows_our_frequency_change_from_the_same_run(results):
    rows = rows_of(rt.division_table(results))
    division_ours = [r for r in rows if r[1] == "division" and r[2] == rt.OURS]
    assert [r[0] for r in division_ours] == ["circle", "square"]
    assert all(float(r[4]) == pytest.approx(-50.0) for r in division_ours)
    paper = [r for r in rows if r[1] == "division" and r[2] == rt.PAPER]
    assert [float(r[4]) for r in paper] == [-44.0, -46.0]


def test_pdq_vs_ij_table_has_one_row_per_robot_and_path_with_the_ratio(results):
    rows = rows_of(rt.pdq_vs_ij_table(results))
    assert [(r[0], r[1]) for r in rows] == [("3", p) for p in PLAN_PATHS if IJ in variants_for(p)]
    assert all(float(r[4]) == pytest.approx(1.0) for r in rows)


def test_cells_print_nan_instead_of_hiding_it_and_dash_only_for_missing_values():
    assert rt.fmt(math.nan) == "nan" and rt.fmt(None) == rt.DASH
    assert rt.fmt(191445.7, integer=True) == "191446" and rt.fmt(1.234e-7) == "1.23e-07"
    assert rt.ratio(1.0, 0.0) is None and rt.ratio(None, 2.0) is None


# ------------------------------------------------------------------ files
def test_result_records_have_the_required_keys_the_paper_row_and_null_for_nan(results):
    records = report.result_records(results)
    assert len(records) == len(results.summaries)
    for record in records:
        assert all(key in record for key in REQUIRED_KEYS)
    circle = next(
        r
        for r in records
        if (r["sections"], r["path"], r["method"]) == (3, "circle", "pdq")
        and r["constraint"] == "subtraction"
    )
    assert circle["paper"]["frequency_hz"] == 1230.0
    four = next(r for r in records if r["sections"] == 4)
    assert four["tip_error_mm_max"] is None and four["paper"] is None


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
    pngs = [p for p in written if p.suffix == ".png"]
    assert {p.name for p in pngs} == {"paths_3d_3_sections.png", "fig4_pdq_vs_ij.png"}
    assert all(p.stat().st_size > 10_000 for p in pngs)
