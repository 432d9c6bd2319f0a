"""Markdown tables, ours beside the paper's (pdqik.bench.paper.tables)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from pdqik.bench.paper import reference as ref
from pdqik.bench.paper import sbs
from pdqik.bench.paper import tables as rt
from pdqik.bench.paper.plan import (
    BASELINES,
    COMPLEX,
    COMPLEX_AIM_AT_L,
    DLS,
    IJ,
    PDQ,
    PLAN_PATHS,
    SQP_HTM,
    variants_for,
)


def rows_of(markdown: str) -> list[list[str]]:
    return [[c.strip() for c in line.strip("|").split("|")] for line in markdown.splitlines()[2:]]


def test_table_i_has_ours_paper_and_ratio_rows_for_every_path_and_the_mean(results):
    rows = rows_of(rt.paper_table(results, PDQ, ref.TABLE_I))
    assert [(r[0], r[1], r[2]) for r in rows] == [
        (p, "sqp-dq", s) for p in (*ref.PAPER_PATH_ORDER, ref.MEAN) for s in (rt.OURS, rt.PAPER, rt.RATIO)
    ]
    circle_ratio = rows[2]
    assert float(circle_ratio[3]) == pytest.approx(2e5 / 1230, rel=5e-3)  # frequency, printed to 3 digits
    assert float(circle_ratio[4]) == pytest.approx(1e-6 / 1.77e-5, rel=5e-3)  # tip error


def test_table_ii_follows_each_path_of_the_papers_ij_with_the_other_baselines_ours_only(results):
    rows = rows_of(rt.paper_table(results, IJ, ref.TABLE_II, others=(DLS, SQP_HTM)))
    circle = [(r[1], r[2]) for r in rows if r[0] == "circle"]
    assert circle == [
        ("pinv-jacobian", rt.OURS),
        ("pinv-jacobian", rt.PAPER),
        ("pinv-jacobian", rt.RATIO),
        ("dls-jacobian", rt.OURS),
        ("sqp-htm", rt.OURS),
    ]
    assert float(rows[1][3]) == 127.0  # the paper's IJ circle
    assert [r[1] for r in rows if r[0] == ref.MEAN] == ["pinv-jacobian"] * 3 + ["dls-jacobian", "sqp-htm"]


def test_sbs_columns_compare_our_forms_with_the_paper_scaled_to_the_run_step(results):
    # the synthetic run is labelled quick but keeps the paper's step: no scaling
    rows = rows_of(rt.paper_table(results, PDQ, ref.TABLE_I))
    headers = [
        c.strip() for c in rt.paper_table(results, PDQ, ref.TABLE_I).splitlines()[0].strip("|").split("|")
    ]
    col = {h: i for i, h in enumerate(headers)}
    ours, paper, ratio = rows[0], rows[1], rows[2]  # headers and rows both lead with Path, Algorithm
    assert float(ours[col["SBS² / rad²"]]) == 2e-6 and float(ours[col["SBS Eq. 14 / rad"]]) == 1e-3
    assert float(paper[col["SBS² / rad²"]]) == 7.53e-7 == float(paper[col["SBS Eq. 14 / rad"]])
    assert float(ratio[col["SBS² without step 1 / rad²"]]) == pytest.approx(1e-6 / 7.53e-7, rel=5e-3)


def test_paper_values_scale_sbs_to_the_step_and_leave_the_rest_alone():
    row = ref.TABLE_I["circle"]
    values = rt.paper_values(row, 0.5)
    assert values[sbs.SQUARED] == values[sbs.WITHOUT_FIRST] == pytest.approx(row.sbs * 2500)
    assert values["sbs_eq14"] == pytest.approx(row.sbs * 50)
    assert values["frequency_hz"] == row.frequency_hz and rt.paper_values(None, 0.5) == {}
    assert "x 2500 for SBS²" in rt.sbs_note(0.5) and "x 1 for SBS²" in rt.sbs_note(0.01)


def test_table_iii_says_which_complex_path_is_which(results):
    changed = dataclasses.replace(
        results,
        summaries=tuple(
            dataclasses.replace(s, first_infeasible_step=84, steps=1375) if s.path == COMPLEX_AIM_AT_L else s
            for s in results.summaries
        ),
    )
    rows = rows_of(rt.complex_table(changed))
    assert [(r[0], r[2]) for r in rows] == [
        (p, s) for p in (COMPLEX, COMPLEX_AIM_AT_L) for s in (rt.OURS, rt.PAPER, rt.RATIO)
    ]
    assert rows[0][1].startswith("away from (0, 0, 0): this report's default")
    assert (
        rows[3][1] == "at (0, 0, L): the paper's wording, infeasible from step 84 of 1375 (6.1 % of the path)"
    )
    assert rows[4][1] == "at (0, 0, L)"  # the paper and ratio rows: short


def test_table_iv_shows_our_frequency_change_from_the_same_run(results):
    rows = rows_of(rt.division_table(results))
    division_ours = [r for r in rows if r[1] == "division" and r[2] == rt.OURS]
    assert [r[0] for r in division_ours] == ["circle", "square"]
    assert all(float(r[4]) == pytest.approx(-50.0) for r in division_ours)
    paper = [r for r in rows if r[1] == "division" and r[2] == rt.PAPER]
    assert [float(r[4]) for r in paper] == [-44.0, -46.0]


def test_the_fig4_table_has_pdq_and_every_baseline_run_per_robot_and_path_with_the_ratio(results):
    rows = rows_of(rt.fig4_table(results))
    assert [(r[0], r[1], r[2]) for r in rows] == [
        ("3", p, v[0])
        for p in PLAN_PATHS
        if IJ in variants_for(p)
        for v in (PDQ, *BASELINES)
        if v in variants_for(p)
    ]
    assert all(r[4] == rt.DASH for r in rows if r[2] == "sqp-dq")
    assert all(float(r[4]) == pytest.approx(1.0) for r in rows if r[2] != "sqp-dq")
    assert [float(r[5]) for r in rows if r[2] == "pinv-jacobian" and r[1] == "circle"] == [
        pytest.approx(1230 / 127, rel=5e-3)
    ]


def test_cells_print_nan_instead_of_hiding_it_and_dash_only_for_missing_values():
    assert rt.fmt(math.nan) == "nan" and rt.fmt(None) == rt.DASH
    assert rt.fmt(191445.7, integer=True) == "191446" and rt.fmt(1.234e-7) == "1.23e-07"
    assert rt.ratio(1.0, 0.0) is None and rt.ratio(None, 2.0) is None


def test_the_spikes_table_has_a_row_per_plotted_variant(tiny_run):
    rows = rows_of(rt.spikes_table(tiny_run))
    assert [(r[0], r[1], r[2]) for r in rows] == [key[1:] for key in tiny_run.groups]
    for row in rows:
        assert int(row[3]) == 2 and int(row[4]) > 0  # two repetitions, their steps
