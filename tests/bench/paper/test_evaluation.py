"""Behaviour of one evaluation run and its metrics (pdqik.bench.paper.evaluation)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pdqik.bench.paper import evaluation as ev
from pdqik.bench.paper.evaluation import EvaluationError, EvaluationOptions, PathTrace, RunLabel
from pdqik.bench.paper.summary import fold_runs
from pdqik.common import target_paths as paths
from pdqik.server.core.layout import OUTPUT_EXTRA
from pdqik.server.core.robot import uniform_robot
from pdqik.server.core.solver import IkSolver, SolverOptions

OUT_EXTRA = OUTPUT_EXTRA  # the solver's output row: nx angles, then the layout's fields


@pytest.fixture(scope="module")
def robot3():
    return uniform_robot(3)


@pytest.fixture(scope="module")
def pdq3(robot3):
    return IkSolver(robot3, SolverOptions())


def fake_trace(config: np.ndarray, tips: np.ndarray, quats: np.ndarray, status=None) -> PathTrace:
    """A trace with hand-set outputs: config (K, nx), tip positions (K, 3), quaternions (K, 4)."""
    k, nx = config.shape
    out = np.zeros((k, nx + OUT_EXTRA))
    out[:, :nx], out[:, nx : nx + 4], out[:, nx + 8 : nx + 11] = config, quats, tips
    out[:, nx + 14] = 3.0  # iterations
    status = np.zeros(k, dtype=np.int64) if status is None else np.asarray(status)
    return PathTrace(out, status, np.full(k, 2000, dtype=np.int64), 1e-3 * k, True, nx)


def line_path(points: np.ndarray) -> paths.TargetPath:
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (points.shape[0], 1))
    return paths.TargetPath("line", points, quat, 1.0, "test line")


LABEL = RunLabel("sqp-dq", "subtraction", 1, "line", 0)


# ------------------------------------------------------------------ options
@pytest.mark.parametrize(
    "field, value, text",
    [
        ("repetitions", 0, "repetitions = 0"),
        ("repetitions", 2.5, "repetitions = 2.5"),
        ("time_cap_s", -1.0, "time_cap_s = -1.0"),
        ("time_cap_s", math.inf, "time_cap_s = inf"),
        ("feasible_tip_mm", 0.0, "feasible_tip_mm = 0.0"),
        ("warmup_steps", -3, "warmup_steps = -3"),
        ("repetitions", 10_001, r"repetitions = 10001, allowed an integer in \[1, 10000\]"),
    ],
)
def test_options_reject_values_outside_their_range_naming_them(field, value, text):
    with pytest.raises(EvaluationError, match=text.replace(".", r"\.")):
        EvaluationOptions(**{field: value})


# ------------------------------------------------------------------ metrics of a hand-made run
def test_summary_of_hand_made_run_matches_hand_computed_errors_and_sbs():
    desired = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    achieved = desired + np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.5], [0.0, 0.0, 0.0]])
    roll = 1e-3  # a rotation about X at step 3 only
    quats = np.array([[1.0, 0, 0, 0], [1.0, 0, 0, 0], [math.cos(roll / 2), math.sin(roll / 2), 0, 0]])
    config = np.array([[0.01, 0.01], [0.11, 0.01], [0.31, 0.01]])  # one section: theta, phi
    rec = ev.summarise(fake_trace(config, achieved, quats), line_path(desired), LABEL, EvaluationOptions())
    assert rec.tip_error_mm_mean == pytest.approx(0.5 / 3, abs=1e-15)
    assert rec.tip_error_mm_max == pytest.approx(0.5, abs=1e-15)
    assert rec.roll_rad == pytest.approx(roll / 3, rel=1e-9)
    assert rec.pitch_rad == pytest.approx(0.0, abs=1e-15) and rec.yaw_rad == pytest.approx(0.0, abs=1e-15)
    assert rec.orientation_rad_max == pytest.approx(roll, rel=1e-9)
    # Over the path's 2 steps (the approach from the first guess is not one): Eq. 14 =
    # (0.1 + 0.2) / (1 section * 2 steps), squared = (0.01 + 0.04) / 2, from step 2: 0.04.
    assert rec.sbs_eq14 == pytest.approx(0.15, abs=1e-12)
    assert rec.sbs_squared == pytest.approx(0.025, abs=1e-12)
    assert rec.sbs_squared_without_first_step == pytest.approx(0.04, abs=1e-12)
    # Step 2 misses by 0.5 mm, step 3 by 1e-3 rad: both infeasible; the first is index 1.
    assert (rec.infeasible_steps, rec.first_infeasible_step, rec.converged) == (2, 1, False)
    assert rec.frequency_hz == pytest.approx(3 / 3e-3)
    assert rec.step_us_p50 == pytest.approx(2.0) and rec.iterations_mean == 3.0


def test_summary_counts_statuses_and_treats_non_finite_output_as_infeasible():
    desired = np.zeros((3, 3))
    config = np.full((3, 2), 0.01)
    tips = np.zeros((3, 3))
    tips[1] = np.nan
    quats = np.tile([1.0, 0, 0, 0], (3, 1))
    rec = ev.summarise(
        fake_trace(config, tips, quats, status=[0, 4, 2]), line_path(desired), LABEL, EvaluationOptions()
    )
    assert (rec.status_ok, rec.status_unreachable, rec.status_invalid) == (1, 1, 1)
    assert rec.infeasible_steps == 1 and rec.first_infeasible_step == 1
    assert rec.tip_error_mm_max == 0.0  # the NaN step is left out of the means, not turned into 0


def test_step_errors_are_nan_exactly_where_the_output_is_not_finite():
    tips = np.zeros((3, 3))
    tips[2, 0] = np.inf
    trace = fake_trace(np.full((3, 2), 0.01), tips, np.tile([1.0, 0, 0, 0], (3, 1)))
    errors = ev.step_errors(trace, line_path(np.zeros((3, 3))))
    assert errors.finite.tolist() == [True, True, False]
    assert np.isnan(errors.orientation_rad[2]).all() and errors.tip_mm[:2].tolist() == [0.0, 0.0]


# ------------------------------------------------------------------ real runs
def test_pdq_run_along_a_coarse_circle_converges_and_matches_the_solver_own_errors(robot3, pdq3):
    path = paths.circle(robot3.total_length_mm, step_mm=1.0)
    trace = ev.track_path(pdq3, path, time_cap_s=60.0)
    rec = ev.summarise(trace, path, RunLabel("sqp-dq", "subtraction", 3, "circle", 0), EvaluationOptions())
    assert rec.completed and rec.converged and rec.steps_solved == rec.steps == len(path)
    assert rec.status_ok == len(path)
    # Our tip error (achieved forward kinematics vs the path) agrees with the solver's field.
    nx = trace.angles
    np.testing.assert_allclose(rec.tip_error_mm_max, trace.outputs[:, nx + 12].max(), atol=1e-9)
    assert rec.tip_error_mm_max < 1e-4 and rec.orientation_rad_max < 1e-7
    assert rec.frequency_hz == pytest.approx(len(path) / trace.wall_s)
    assert trace.step_ns.sum() * 1e-9 <= trace.wall_s  # per-step times lie inside the loop time


def test_every_run_starts_from_the_first_guess_so_repetitions_repeat(robot3, pdq3):
    path = paths.square(robot3.total_length_mm, step_mm=2.0)
    first = ev.track_path(pdq3, path, 60.0)
    second = ev.track_path(pdq3, path, 60.0)
    np.testing.assert_array_equal(first.outputs[:, : first.angles], second.outputs[:, : second.angles])


def test_time_cap_stops_the_run_and_the_summary_says_did_not_converge(robot3, pdq3):
    path = paths.circle(robot3.total_length_mm, step_mm=1.0)
    trace = ev.track_path(pdq3, path, time_cap_s=1e-9)
    assert not trace.completed and trace.outputs.shape[0] == 1
    rec = ev.summarise(trace, path, RunLabel("sqp-dq", "subtraction", 3, "circle", 0), EvaluationOptions())
    summary = fold_runs([rec], time_cap_s=1e-9)
    assert not summary.converged and not summary.completed
    assert summary.outcome.startswith("did not converge: time cap of 1e-09 s reached after 1 of")


def test_backbone_sample_picks_evenly_spaced_configurations():
    config = np.arange(20, dtype=float).reshape(10, 2)
    trace = fake_trace(config, np.zeros((10, 3)), np.tile([1.0, 0, 0, 0], (10, 1)))
    np.testing.assert_array_equal(ev.backbone_sample(trace, 4)[:, 0], [0.0, 6.0, 12.0, 18.0])
