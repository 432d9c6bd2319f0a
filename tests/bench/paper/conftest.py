"""Fixtures of the paper-evaluation tests: a synthetic result set (tables and files without a
run) and one tiny real run of the plan, with its raw data, shared by the modules' tests."""

from __future__ import annotations

import dataclasses
import math

import pytest

from pdqik.bench.paper import evaluation as ev
from pdqik.bench.paper.density import DensityOptions
from pdqik.bench.paper.plan import DIV, PDQ, PLAN_PATHS, PaperConfig, PaperResults, run_plan, variants_for
from pdqik.bench.paper.summary import Summary

MACHINE = {
    "platform": "test",
    "python": "3",
    "cpus": 2,
    "git": "abc",
    "git_commit": "abc0123",
    "processor": "test CPU",
    "date_utc": "2026-01-01 00:00 UTC",
    "load_average_start": 1.0,
    "load_average_end": 1.5,
}


def make_summary(n: int, path: str, variant: tuple[str, str], **changes) -> Summary:
    """A converged Summary with round numbers; ``changes`` override fields."""
    values = dict(
        algorithm=variant[0],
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
        sbs_eq14=1e-3,
        sbs_squared=2e-6,
        sbs_squared_without_first_step=1e-6,
        iterations_mean=2.0,
        iterations_max=7.0,
        evaluations_mean=3.0,
    )
    values.update(changes)
    return Summary(**values)


@pytest.fixture()
def summary_factory():
    """``make_summary`` for tests that build their own result sets."""
    return make_summary


@pytest.fixture()
def results() -> PaperResults:
    """Summaries for every 3-section variant and one 4-section circle; no runs, no map."""
    summaries = [
        make_summary(3, p, v, frequency_hz=1e5 if v == DIV else 2e5)
        for p in PLAN_PATHS
        for v in variants_for(p)
    ]
    summaries.append(make_summary(4, "circle", PDQ, tip_error_mm_max=math.nan))
    config = PaperConfig(sections=(3, 4), density=None, label="quick")
    return PaperResults(
        config, (), tuple(summaries), {}, {}, None, {3: 0.1, 4: 0.2}, {3: "key3", 4: "key4"}, 1.0, MACHINE
    )


TINY = PaperConfig(
    sections=(3,),
    step_mm=2.0,
    evaluation=ev.EvaluationOptions(repetitions=2, time_cap_s=20.0, warmup_steps=10),
    aim_at_sections=(),
    density=DensityOptions(grid_points=5, starts=2, samples=2_000, directions=3),
    label="quick",
)


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> PaperResults:
    """The plan on the 3-section robot at a 2 mm step, twice, raw data in a temporary folder."""
    raw = tmp_path_factory.mktemp("tiny-raw")
    return dataclasses.replace(run_plan(TINY, raw_dir=raw), command="pdq-bench paper --tiny")


@pytest.fixture(scope="session")
def tiny_report(tiny_run, tmp_path_factory):
    """The report folder of ``tiny_run``, plots included: (files written, folder)."""
    pytest.importorskip("matplotlib")
    from pdqik.bench.paper.report import write_report

    out = tmp_path_factory.mktemp("tiny-report")
    return write_report(tiny_run, out, plots=True), out
