"""The report's SBS derivation, computed from the run (pdqik.bench.paper.sbs_text)."""

from __future__ import annotations

import math

import pytest

from pdqik.bench.paper import sbs, sbs_text
from pdqik.bench.paper.plan import PDQ
from pdqik.bench.paper.tables import find


def test_the_circle_floor_comes_from_the_measured_phi_turns(tiny_run):
    floor, turns = sbs_text.circle_floor(tiny_run)
    assert turns == pytest.approx([1.0, 1.0, 1.0], abs=1e-9)
    circle = find(tiny_run, 3, "circle", PDQ)
    assert floor == pytest.approx(3 * (2 * math.pi / (circle.steps - 1)) ** 2, rel=1e-9)
    assert circle.sbs_squared == pytest.approx(floor, rel=0.05)


def test_the_dual_loop_first_step_carries_a_large_phi_jump_and_the_circle_an_ordinary_step(tiny_run):
    assert sbs_text.first_step_phi_jump_rad(tiny_run, "dual_loop") > 0.5
    circle = find(tiny_run, 3, "circle", PDQ)
    ordinary = 2 * math.pi / (circle.steps - 1)  # every step turns phi by the same angle
    assert sbs_text.first_step_phi_jump_rad(tiny_run, "circle") == pytest.approx(ordinary, rel=0.05)
    assert math.isnan(sbs_text.first_step_phi_jump_rad(tiny_run, "complex_aim_at_L"))  # not run


def test_the_forms_table_divides_each_form_by_the_paper_at_this_step(tiny_run):
    rows = [line.split("|")[1:-1] for line in sbs_text.forms_table(tiny_run).splitlines()[2:]]
    by_path = {r[0].strip(): [c.strip() for c in r] for r in rows}
    assert list(by_path) == ["circle", "square", "spiral", "dual_loop", "complex"]
    assert by_path["dual_loop"][2] == "left out" and by_path["circle"][2] == "kept"
    circle = find(tiny_run, 3, "circle", PDQ)
    paper = sbs.paper_at_step(7.53e-7, tiny_run.config.step_mm)
    assert float(by_path["circle"][8]) == pytest.approx(circle.sbs_squared / paper, rel=5e-3)


def test_the_section_shows_the_derivation_with_this_run_numbers(tiny_run):
    text = "\n".join(sbs_text.sbs_section(tiny_run))
    assert "P = 12441" in text and "7.65e-07" in text and "P = 12541" in text
    assert "dual_loop" in text and "Cauchy-Schwarz" in text


def test_the_targets_are_the_circle_at_its_floor_and_no_primitive_path_above_the_paper(tiny_run):
    rows = sbs_text.target_rows(tiny_run)
    assert [r[2] for r in rows] == ["yes", "yes"]
    assert "floor" in rows[0][0] and "1.05 x Table I" in rows[1][0]
