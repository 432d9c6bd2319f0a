"""The evaluation as a plan of runs (pdqik.bench.paper.plan)."""

from __future__ import annotations

import dataclasses

import pytest

from pdqik.bench.paper import evaluation as ev
from pdqik.bench.paper.plan import (
    COMPLEX,
    COMPLEX_AIM_AT_L,
    DIV,
    DLS,
    IJ,
    PDQ,
    QUICK,
    SQP_HTM,
    PaperConfig,
    plan_paths,
    planned_steps,
    plot_sections,
    run_plan,
    variant_options,
    variants_for,
)

SMALL = PaperConfig(
    sections=(4, 3),
    step_mm=4.0,
    evaluation=ev.EvaluationOptions(repetitions=1, time_cap_s=20.0, warmup_steps=0),
    aim_at_sections=(),
    density=None,
    label="quick",
)


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    raw = tmp_path_factory.mktemp("small-raw")
    return run_plan(SMALL, raw_dir=raw), raw


def test_every_variant_gets_the_papers_options_and_its_own_algorithm():
    for variant in (PDQ, IJ, DLS, SQP_HTM, DIV):
        options = variant_options(variant)
        assert options.algorithm == variant[0] and not options.restore and options.restarts == 0
        assert options.continuation_steps == ev.paper_options().continuation_steps
    assert variant_options(DIV).constraint == "division" and variant_options(IJ).constraint == "subtraction"


def test_the_paper_robot_is_plotted_when_run_and_the_first_robot_otherwise():
    assert plot_sections(QUICK) == 3
    assert plot_sections(dataclasses.replace(QUICK, sections=(5, 4))) == 5


def test_variants_per_path_follow_the_paper_tables():
    assert variants_for("circle") == (PDQ, IJ, DLS, SQP_HTM, DIV)
    assert variants_for("spiral") == (PDQ, IJ, DLS, SQP_HTM)
    assert variants_for(COMPLEX) == (PDQ, IJ) and variants_for(COMPLEX_AIM_AT_L) == (PDQ,)
    assert COMPLEX_AIM_AT_L in plan_paths(QUICK, 3) and COMPLEX_AIM_AT_L not in plan_paths(QUICK, 4)


def test_every_variant_of_every_robot_writes_one_raw_file_and_only_the_plotted_robot_stays_in_memory(small):
    results, raw = small
    assert sorted(p.name for p in raw.iterdir()) == sorted(p.name for p in results.raw_files)
    assert len(results.raw_files) == len(results.summaries)
    assert {key[0] for key in results.groups} == {3}
    assert len(results.groups) == sum(1 for s in results.summaries if s.sections == 3)


def test_the_progress_total_counts_every_solver_call_of_the_runs(small):
    results, _raw = small
    assert planned_steps(SMALL) == sum(r.steps_solved for r in results.runs)


def test_no_raw_folder_writes_no_files_but_keeps_the_plotted_groups():
    results = run_plan(dataclasses.replace(SMALL, sections=(3,)))
    assert results.raw_files == () and results.groups
