"""`pdq-bench paper --quick`: the whole pipeline once, and its report folder read back."""

from __future__ import annotations

import csv
import json
import math
import re
import time

import pytest

from pdqik.bench import cli as bench_cli
from pdqik.bench.paper import command as bench_paper
from pdqik.bench.paper import reference as ref
from pdqik.bench.paper import report, sbs
from pdqik.bench.paper.ij_claim import paragraph
from pdqik.bench.paper.plan import BASELINES, DLS, IJ, PDQ, QUICK, SQP_HTM, VARIANTS, plan_paths, variants_for
from pdqik.bench.paper.rawdata import RAW_DIR_NAME, load_group
from pdqik.bench.paper.tables import DASH, OURS, PAPER, RATIO

SOURCES = (OURS, PAPER, RATIO)


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper-quick")
    begin = time.monotonic()
    code = bench_cli.main(["paper", "--quick", "--quiet", "--out", str(out)])
    return code, time.monotonic() - begin, out


def tables(markdown: str) -> dict[str, list[list[str]]]:
    """Every Markdown table, keyed by the heading above it (a second one: "heading #2")."""
    found, heading, current = {}, "", None
    for line in markdown.splitlines():
        if line.startswith("#"):
            heading, current = line.lstrip("# ").strip(), None
        elif line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if current is None:
                key, k = heading, 1
                while key in found:
                    k += 1
                    key = f"{heading} #{k}"
                current = found[key] = [cells]  # header row
            elif not set("".join(cells)) <= set("-"):
                current.append(cells)
        else:
            current = None
    return found


def assert_numeric_cells_finite(rows: list[list[str]], numeric_from: int, text_columns=()) -> None:
    for row in rows[1:]:
        for i, cell in enumerate(row[numeric_from:], start=numeric_from):
            if i in text_columns:
                continue
            if cell == DASH:
                assert OURS not in row, f"an 'ours' row has no value: {row}"
                continue
            assert math.isfinite(float(cell)), f"not finite: {cell!r} in {row}"


def test_quick_run_succeeds_and_writes_every_file(quick):
    # how long --quick takes is measured and reported (benchmark figures), not asserted here
    code, _elapsed, out = quick
    assert code == 0
    for name in (report.REPORT_NAME, report.JSON_NAME, report.CSV_NAME, report.INFO_NAME):
        assert (out / name).stat().st_size > 0, name
    for stem in (
        "paths_3d_3_sections",
        "fig4_pdq_vs_ij",
        "fig4_pdq_vs_ij_7",
        "fig3_density",
        "ours_vs_paper_pdq_3_sections",
        "ours_vs_paper_ij_3_sections",
        "solve_time_trace_3_sections",
        "solve_time_cdf_3_sections",
        "errors_along_path_3_sections",
    ):
        for suffix in ("png", "svg"):
            assert (out / f"{stem}.{suffix}").stat().st_size > 5_000, (stem, suffix)


def test_tables_i_to_iv_have_every_row_and_only_finite_numbers(quick):
    found = tables((quick[2] / report.REPORT_NAME).read_text())
    table_i = found["Table I: three sections, PDQ (subtraction, Eq. 12)"]
    table_ii = found["Table II: three sections, pseudo-inverse Jacobian (IJ)"]
    paths = (*ref.PAPER_PATH_ORDER, ref.MEAN)
    assert [tuple(r[:3]) for r in table_i[1:]] == [(p, PDQ[0], s) for p in paths for s in SOURCES]
    paper_ij = [[(p, IJ[0], s) for s in SOURCES] for p in paths]
    ours_only = [[(p, v[0], OURS) for v in (DLS, SQP_HTM)] for p in paths]
    expected_ii = [row for k in range(4) for row in paper_ij[k] + ours_only[k]] + paper_ij[4] + ours_only[4]
    assert [tuple(r[:3]) for r in table_ii[1:]] == expected_ii
    for rows in (table_i, table_ii):
        assert_numeric_cells_finite(rows, 3)
    table_iii = found["Table III: three sections, PDQ on the complex path"]
    assert [(r[0], r[2]) for r in table_iii[1:]] == [
        (p, s) for p in ("complex", "complex_aim_at_L") for s in SOURCES
    ]
    assert table_iii[1][1].startswith("away from (0, 0, 0)") and table_iii[4][1].startswith("at (0, 0, L)")
    assert_numeric_cells_finite(table_iii, 3)
    table_iv = found["Table IV: three sections, PDQ subtraction (Eq. 12) vs division (Eq. 16)"]
    assert [tuple(r[:3]) for r in table_iv[1:]] == [
        (p, c, s) for p in ("circle", "square") for c in ("subtraction", "division") for s in SOURCES
    ]
    for row in table_iv[1:]:
        for cell in row[3:]:
            assert cell == DASH or math.isfinite(float(cell)), row


def test_per_robot_tables_and_fig4_data_cover_every_robot_path_and_method(quick):
    found = tables((quick[2] / report.REPORT_NAME).read_text())
    for n in QUICK.sections:
        rows = found[f"{n} sections ({n} x 55 mm, L = {55 * n} mm)"]
        expected = [
            (p, a, c) for p in plan_paths(QUICK, n) for (a, c) in sorted(variants_for(p), key=VARIANTS.index)
        ]
        assert [tuple(r[:3]) for r in rows[1:]] == expected
        assert_numeric_cells_finite(rows, 3, text_columns=(20,))
    fig4 = found["Fig. 4 data: PDQ vs IJ per robot and path (same run)"]
    expected = [
        (str(n), p, a)
        for n in QUICK.sections
        for p in plan_paths(QUICK, n)
        for (a, _c) in (PDQ, *BASELINES)
        if IJ in variants_for(p) and (a, _c) in variants_for(p)
    ]
    assert [tuple(r[:3]) for r in fig4[1:]] == expected
    assert_numeric_cells_finite(fig4, 3, text_columns=(10,))
    statements = found["Fig. 4 data: PDQ vs IJ per robot and path (same run) #2"]
    assert len(statements) - 1 == 3  # 6-section tip error and frequency, 5-6 section square
    assert_numeric_cells_finite(statements, 1)


def test_results_json_and_csv_hold_every_record_with_finite_numbers(quick):
    out = quick[2]
    records = json.loads((out / report.JSON_NAME).read_text())
    expected = sum(len(variants_for(p)) for n in QUICK.sections for p in plan_paths(QUICK, n))
    assert len(records) == expected
    for r in records:
        for key in (
            "frequency_hz",
            "tip_error_mm_mean",
            "tip_error_mm_max",
            "pitch_rad",
            "yaw_rad",
            "roll_rad",
            "sbs_eq14",
            "sbs_squared",
            "sbs_squared_without_first_step",
        ):
            assert isinstance(r[key], float) and math.isfinite(r[key]), (key, r)
        assert r["sbs_compared"] in (sbs.SQUARED, sbs.WITHOUT_FIRST) and r["step_mm"] == QUICK.step_mm
        assert r["constraint"] in ("subtraction", "division", "pose_error") and isinstance(
            r["converged"], bool
        )
        assert 1.0 <= r["iterations_mean"] <= r["iterations_max"] <= r["evaluations_mean"] * r["steps"]
        assert r["evaluations_mean"] >= r["iterations_mean"]
    with (out / report.CSV_NAME).open() as handle:
        runs = list(csv.DictReader(handle))
    assert len(runs) == sum(r["repetitions"] for r in records)


def test_every_robot_has_pinv_and_dls_records_on_every_primitive_path(quick):
    records = json.loads((quick[2] / report.JSON_NAME).read_text())
    have = {(r["sections"], r["path"], r["algorithm"]) for r in records}
    for n in QUICK.sections:
        for path in ref.PAPER_PATH_ORDER:
            for algorithm in ("sqp-dq", "pinv-jacobian", "dls-jacobian", "sqp-htm"):
                assert (n, path, algorithm) in have


def test_the_pdq_ij_paragraph_of_the_report_is_the_one_results_json_gives(quick):
    records = json.loads((quick[2] / report.JSON_NAME).read_text())
    text = paragraph(records)
    assert text in (quick[2] / report.REPORT_NAME).read_text()
    assert "at 3 sections" in text and "pinv-jacobian" in text


def test_sbs_squared_meets_the_bar_the_paper_sets_at_this_run_step(quick):
    # The circle's SBS² is at its floor n (2 pi / P)^2 (every phi turns once), and no primitive
    # path is above the paper's value scaled to this step (first step left out where said).
    records = json.loads((quick[2] / report.JSON_NAME).read_text())
    pdq3 = {r["path"]: r for r in records if (r["sections"], r["algorithm"], r["constraint"]) == (3, *PDQ)}
    circle = pdq3["circle"]
    floor = 3 * (2 * math.pi / (circle["steps"] - 1)) ** 2
    assert circle["sbs_squared"] == pytest.approx(floor, rel=0.05)
    for path in ref.PAPER_PATH_ORDER:
        r = pdq3[path]
        bar = r["paper"]["sbs"] * (r["step_mm"] / 0.01) ** 2
        assert r["paper"]["sbs_at_step"] == pytest.approx(bar)
        assert r[r["sbs_compared"]] <= 1.05 * bar, (path, r[r["sbs_compared"]], bar)
    assert pdq3["dual_loop"]["sbs_compared"] == sbs.WITHOUT_FIRST
    assert pdq3["dual_loop"]["sbs_squared"] > 1.05 * pdq3["dual_loop"]["paper"]["sbs_at_step"]  # why


def test_every_record_has_its_raw_per_step_data(quick):
    out = quick[2]
    records = json.loads((out / report.JSON_NAME).read_text())
    files = sorted((out / RAW_DIR_NAME).glob("*.npz"))
    assert len(files) == len(records)
    for r in records:
        data = load_group(
            out / RAW_DIR_NAME / f"{r['sections']}s_{r['path']}_{r['algorithm']}_{r['constraint']}.npz"
        )
        assert data["configuration_rad"].shape[1] == 2 * r["sections"]
        assert data["step_ns"].shape == (data["wall_s"].size, r["steps"])
        assert data["tip_error_mm"].shape[0] == data["steps_solved"][0]


def test_the_report_has_no_internal_work_items_and_states_its_command(quick):
    text = (quick[2] / report.REPORT_NAME).read_text()
    assert not re.search(r"\bissues?\b", text, re.IGNORECASE)
    assert f"- Command: `pdq-bench paper --quick --out {quick[2]}`" in text


def test_primitive_paths_converge_in_the_quick_run(quick):
    records = json.loads((quick[2] / report.JSON_NAME).read_text())
    primitive = [r for r in records if r["path"] in (*ref.PAPER_PATH_ORDER, "complex")]
    assert primitive and all(r["converged"] for r in primitive)


def test_an_unknown_flag_after_the_sub_command_gets_the_sub_commands_usage(capsys):
    with pytest.raises(SystemExit) as info:
        bench_cli.main(["paper", "--bogus"])
    err = capsys.readouterr().err
    assert info.value.code == 2
    assert (
        err.startswith("usage: pdq-bench paper")
        and "pdq-bench paper: error: unrecognized arguments: --bogus" in err
    )


def test_help_explains_every_flag(capsys):
    with pytest.raises(SystemExit):
        bench_cli.main(["paper", "--help"])
    text = capsys.readouterr().out
    for flag in (
        "--quick",
        "--out",
        "--sections",
        "--step-mm",
        "--repetitions",
        "--time-cap-s",
        "--density-grid",
        "--density-starts",
        "--density-directions",
        "--no-density",
        "--no-plots",
        "--no-raw",
        "--quiet",
    ):
        assert flag in text


def test_the_command_line_is_rebuilt_from_the_flags_given():
    args = bench_cli.build_parser(["paper"]).parse_args(
        ["paper", "--sections", "3", "4", "--step-mm", "0.1", "--no-raw", "--out", "x", "--seed", "2"]
    )
    assert (
        bench_paper.command_line(args)
        == "pdq-bench paper --out x --sections 3 4 --step-mm 0.1 --seed 2 --no-raw"
    )
    default = bench_cli.build_parser(["paper"]).parse_args(["paper"])
    assert bench_paper.command_line(default) == "pdq-bench paper --out paper-report"


def test_no_raw_and_no_plots_write_neither(tmp_path):
    argv = ["paper", "--quiet", "--no-plots", "--no-raw", "--no-density", "--sections", "3"]
    argv += ["--step-mm", "5", "--repetitions", "1", "--aim-at-repetitions", "1", "--out", str(tmp_path)]
    assert bench_cli.main(argv) == 0
    assert not (tmp_path / RAW_DIR_NAME).exists() and not list(tmp_path.glob("*.png"))


@pytest.mark.parametrize(
    "argv, text",
    [
        (["--sections", "0"], "--sections [0]: every value must be in 1..32"),
        (["--step-mm", "50"], "--step-mm 50.0: allowed 0.001..10 mm"),
        (["--repetitions", "0"], "repetitions = 0"),
    ],
)
def test_bad_flags_are_refused_with_the_value_the_range_and_the_sub_commands_usage(
    argv, text, capsys, tmp_path
):
    with pytest.raises(SystemExit) as info:
        bench_cli.main(["paper", "--quiet", "--no-plots", "--out", str(tmp_path), *argv])
    err = capsys.readouterr().err
    assert info.value.code == 2 and text in err and err.startswith("usage: pdq-bench paper")
    assert not (tmp_path / report.REPORT_NAME).exists()
    assert bench_paper.DEFAULT_OUT == "paper-report"
