"""Folding the repetitions of one variant into a Summary (pdqik.bench.paper.summary)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pdqik.bench.paper import evaluation as ev
from pdqik.bench.paper.evaluation import EvaluationError, EvaluationOptions, PathTrace, RunLabel
from pdqik.bench.paper.summary import Summary, fold_runs
from pdqik.common import target_paths as paths
from pdqik.server.core.layout import OUTPUT_EXTRA

LABEL = RunLabel("sqp-dq", "subtraction", 1, "line", 0)


def base_record() -> ev.RunRecord:
    """The record of a two-step run that stands still at the first guess."""
    k, nx = 2, 2
    out = np.zeros((k, nx + OUTPUT_EXTRA))
    out[:, :nx], out[:, nx] = 0.01, 1.0  # configuration, quaternion w
    trace = PathTrace(out, np.zeros(k, dtype=np.int64), np.full(k, 2000, dtype=np.int64), 2e-3, True, nx)
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (k, 1))
    path = paths.TargetPath("line", np.zeros((k, 3)), quat, 1.0, "test line")
    return ev.summarise(trace, path, LABEL, EvaluationOptions())


def record(**changes) -> ev.RunRecord:
    return dataclasses.replace(base_record(), **changes)


def test_fold_runs_takes_median_frequency_and_worst_errors():
    runs = [
        record(repetition=i, frequency_hz=f, tip_error_mm_max=t, step_us_p99=p)
        for i, (f, t, p) in enumerate([(100.0, 1e-6, 5.0), (300.0, 3e-6, 9.0), (200.0, 2e-6, 7.0)])
    ]
    s = fold_runs(runs, 600.0)
    assert (s.frequency_hz, s.frequency_hz_min, s.frequency_hz_max) == (200.0, 100.0, 300.0)
    assert s.tip_error_mm_max == 3e-6 and s.step_us_p99 == 7.0
    assert s.repetitions == 3 and s.converged and s.outcome == "converged"


def test_fold_runs_reports_infeasible_steps_as_did_not_converge():
    s = fold_runs([record(), record(infeasible_steps=5, converged=False, first_infeasible_step=1)], 600.0)
    assert not s.converged and s.outcome == "did not converge: 5 of 2 steps infeasible"
    assert s.first_infeasible_step == 1


def test_fold_runs_refuses_empty_and_mixed_groups():
    with pytest.raises(EvaluationError, match="at least one run"):
        fold_runs([], 1.0)
    with pytest.raises(EvaluationError, match="one group at a time"):
        fold_runs([record(), record(path="other")], 1.0)


def test_fold_runs_averages_every_sbs_form_and_skips_nan_repetitions():
    runs = [
        record(repetition=0, sbs_eq14=1e-3, sbs_squared=2e-6, sbs_squared_without_first_step=1e-6),
        record(repetition=1, sbs_eq14=3e-3, sbs_squared=4e-6, sbs_squared_without_first_step=math.nan),
    ]
    s = fold_runs(runs, 600.0)
    assert (s.sbs_eq14, s.sbs_squared) == (pytest.approx(2e-3), pytest.approx(3e-6))
    assert s.sbs_squared_without_first_step == pytest.approx(1e-6)


def test_every_run_record_figure_has_a_summary_field_of_the_same_name_or_a_fold():
    summary_fields = {f.name for f in dataclasses.fields(Summary)}
    folded = {"seconds", "repetition", "steps_solved"} | {
        n for n in ev.RunRecord.field_names() if n.startswith("status_")
    }
    assert set(ev.RunRecord.field_names()) - summary_fields <= folded
