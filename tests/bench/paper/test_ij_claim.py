"""Whether the paper's ~10x holds, and why, written from results.json's records
(pdqik.bench.paper.ij_claim)."""

from __future__ import annotations

import copy
import math

import pytest

from pdqik.bench.paper import ij_claim, report
from pdqik.common.target_paths import PRIMITIVE_PATH_NAMES


@pytest.fixture()
def records(results):
    """results.json's records of the synthetic run: every algorithm at 2e5 Hz, 2 iterations."""
    return report.result_records(results)


def _set(records, algorithm, sections=3, **values):
    out = copy.deepcopy(records)
    for r in out:
        if r["algorithm"] == algorithm and r["sections"] == sections:
            r.update(values)
    return out


def test_the_pooled_ratio_is_exactly_iterations_times_cost_per_iteration(records):
    changed = _set(records, "pinv-jacobian", frequency_hz=4e4, iterations_mean=1.0)
    (c,) = ij_claim.comparisons(changed)
    assert c.ratio == pytest.approx(5.0)
    assert c.iteration_ratio == pytest.approx(0.5) and c.cost_ratio == pytest.approx(10.0)
    assert c.ratio == pytest.approx(c.iteration_ratio * c.cost_ratio, rel=1e-12)
    assert c.pdq.us_per_iteration == pytest.approx(1e6 / (2e5 * 2.0))


def test_paths_are_pooled_by_their_steps_and_time():
    figures = zip(PRIMITIVE_PATH_NAMES, (100, 300, 100, 500), (1e5, 2e5, 1e5, 5e5), (1, 2, 3, 4), strict=True)
    rows = [
        {"algorithm": "sqp-dq", "constraint": "subtraction", "sections": 3, "path": p, "completed": True,
         "steps": steps, "frequency_hz": hz, "iterations_mean": it, "evaluations_mean": it + 1.0}
        for p, steps, hz, it in figures
    ]  # fmt: skip
    pooled = ij_claim.pooled(rows, "sqp-dq", 3)
    seconds = 100 / 1e5 + 300 / 2e5 + 100 / 1e5 + 500 / 5e5
    assert pooled.steps == 1000 and pooled.seconds == pytest.approx(seconds)
    assert pooled.hz == pytest.approx(1000 / seconds)
    assert pooled.iterations == pytest.approx((100 + 600 + 300 + 2000) / 1000)


def test_the_paragraph_quotes_the_ratio_and_its_factors_from_the_records(records):
    changed = _set(records, "pinv-jacobian", frequency_hz=4e4, iterations_mean=1.0)
    text = ij_claim.paragraph(changed)
    assert text.startswith("**Does the paper's ~10x hold for compiled code?** **Yes**")
    assert "runs at 5 times the frequency" in text and "(5x at 3 sections; the paper: 9.9x" in text
    assert "The IJ takes 1 iterations per step against PDQ's 2 (factor 0.5)" in text
    assert "at 3 sections 5 = 0.5 x 10." in text
    assert "PDQ takes over 10 % more iterations per step than the IJ on 1 of 1 robots" in text


def test_a_ratio_below_half_of_ten_is_a_no_and_the_same_iterations_say_nothing_of_them(records):
    text = ij_claim.paragraph(records)  # every algorithm at the same frequency and iterations
    assert text.startswith("**Does the paper's ~10x hold for compiled code?** **No**")
    assert "runs at 1 times the frequency" in text and "more iterations per step" not in text


def test_holding_for_some_robots_names_them(records):
    three = [r for r in records if r["sections"] == 3]
    four = [{**r, "sections": 4} for r in _set(three, "pinv-jacobian", frequency_hz=2e4)]
    text = ij_claim.paragraph(three + four)
    assert "**Only for 1 of 2 robots** (4 sections)" in text
    assert "over 3 to 4 sections" in text


def test_a_robot_without_every_primitive_path_completed_is_left_out(records):
    capped = copy.deepcopy(records)
    next(r for r in capped if (r["algorithm"], r["path"]) == ("pinv-jacobian", "square"))["completed"] = False
    assert ij_claim.comparisons(capped) == []
    assert "did not both complete the four primitive paths on any robot" in ij_claim.paragraph(capped)
    gone = [r for r in records if (r["algorithm"], r["path"]) != ("sqp-dq", "spiral")]
    assert ij_claim.pooled(gone, "sqp-dq", 3) is None
    nan = _set(records, "sqp-dq", frequency_hz=None)  # results.json writes NaN as null
    assert ij_claim.pooled(nan, "sqp-dq", 3) is None


def test_the_other_baselines_and_pdqs_division_form_are_kept_apart(records):
    changed = _set(records, "dls-jacobian", frequency_hz=1e5)
    text = ij_claim.paragraph(changed)
    assert "against damped least squares (`dls-jacobian`, lambda = 0.01 mm) it is 2" in text
    pdq = ij_claim.pooled(records, "sqp-dq", 3)
    assert pdq is not None and math.isclose(pdq.hz, 2e5)  # the division records (1e5 Hz) are not PDQ's


def test_the_section_has_the_paragraph_and_one_table_row_per_robot(records):
    lines = ij_claim.claim_section(records)
    assert lines[0] == "## PDQ against the paper's IJ, both compiled"
    assert lines[2] == ij_claim.paragraph(records)
    table = [row for line in lines for row in line.splitlines() if row.startswith("| 3 |")]
    assert len(table) == 1 and table[0].split("|")[4].strip() == "1"  # PDQ/IJ
