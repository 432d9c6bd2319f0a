"""The compiled solver through its public Python API (every algorithm: test_algorithms.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pdqik.common.target_paths import circle
from pdqik.proto.pose import Pose
from pdqik.server.core import kinematics as kin
from pdqik.server.core.dual_quaternion import rotation_angle_rad
from pdqik.server.core.errors import InvalidConfigurationError, InvalidPoseError, SolverOptionsError
from pdqik.server.core.robot import load_robot, robot_from_dict, uniform_robot
from pdqik.server.core.solver import INITIAL_GUESS_RAD, IkSolver, SolverOptions, SolveStatus

TIP_TOL_MM = 1e-5
ORIENT_TOL_RAD = 1e-6


def _random_config(robot, rng, fraction=0.9):
    n = robot.n_sections
    x = np.empty(2 * n)
    x[0::2] = rng.uniform(-fraction, fraction, n) * np.array(robot.max_bending_rad())
    x[1::2] = rng.uniform(-math.pi, math.pi, n)
    return x


def _target(robot, x):
    pos, quat = kin.tip_pose(robot, x)
    return np.r_[pos, quat]


def _nearby_start(robot, x, rng):
    """x disturbed by 0.05 rad per angle (as a warm start along a path), theta kept in limits."""
    start = x + rng.normal(scale=0.05, size=x.size)
    limits = np.array(robot.max_bending_rad())
    start[0::2] = np.clip(start[0::2], -limits, limits)
    return start


def _assert_reaches(robot, result, target):
    assert result.status == SolveStatus.OK, result
    pos, quat = kin.tip_pose(robot, result.configuration())  # checked with our own FK, not the solver's
    assert np.linalg.norm(pos - target[:3]) < TIP_TOL_MM
    assert rotation_angle_rad(quat, target[3:]) < ORIENT_TOL_RAD
    assert result.position_error_mm < TIP_TOL_MM


ROBOTS = [pytest.param(n, id=f"{n}-sections") for n in range(1, 13)]


@pytest.mark.parametrize("n", ROBOTS)
def test_round_trip_from_seeded_random_reachable_configurations(n):
    robot = uniform_robot(n)
    solver = IkSolver(robot)
    rng = np.random.default_rng(1000 + n)
    for _ in range(15):
        x = _random_config(robot, rng)
        solver.reset(_nearby_start(robot, x, rng))
        target = _target(robot, x)
        _assert_reaches(robot, solver.solve(target), target)


def test_round_trip_on_the_unequal_length_robot(robots_dir):
    robot = load_robot(robots_dir / "unequal4.toml")
    solver = IkSolver(robot)
    rng = np.random.default_rng(44)
    for _ in range(20):
        x = _random_config(robot, rng)
        solver.reset(_nearby_start(robot, x, rng))
        target = _target(robot, x)
        _assert_reaches(robot, solver.solve(target), target)


def test_most_moderate_jumps_from_the_papers_first_guess_are_reached_and_none_break(paper_robot):
    # A jump from the straight robot to an arbitrary pose with roll is the hard case (near straight,
    # roll is out of reach to first order); measured: 32-35 of 40 reach it. Path tracking, the
    # paper's use, starts next to the previous solution instead.
    solver = IkSolver(paper_robot)
    rng = np.random.default_rng(3)
    reached = 0
    for _ in range(40):
        x = _random_config(paper_robot, rng, fraction=0.3)
        solver.reset()
        assert solver.configuration == pytest.approx([INITIAL_GUESS_RAD] * 6)
        target = _target(paper_robot, x)
        result = solver.solve(target)
        assert all(math.isfinite(v) for v in result.values)
        assert max(abs(t) for t in result.theta_rad) <= math.radians(100.0) + 1e-12
        if result.status == SolveStatus.OK:
            _assert_reaches(paper_robot, result, target)
            reached += 1
    assert reached >= 30


def test_tracks_the_papers_circle_with_every_step_converged(paper_robot):
    path = circle(paper_robot.total_length_mm, step_mm=0.5)
    solver = IkSolver(paper_robot)
    for pose in path.poses():
        result = solver.solve(pose)
        assert result.status == SolveStatus.OK
        assert result.position_error_mm < TIP_TOL_MM and result.orientation_error_rad < ORIENT_TOL_RAD


@pytest.mark.parametrize("algorithm,constraint", [("sqp-dq", "division"), ("sqp-htm", "subtraction")])
def test_division_constraints_and_the_sqp_on_the_htm_model_reach_the_same_targets(
    paper_robot, algorithm, constraint
):
    solver = IkSolver(paper_robot, SolverOptions(algorithm=algorithm, constraint=constraint))
    rng = np.random.default_rng(8)
    for _ in range(10):
        x = _random_config(paper_robot, rng)
        solver.reset(_nearby_start(paper_robot, x, rng))
        target = _target(paper_robot, x)
        _assert_reaches(paper_robot, solver.solve(target), target)


def test_redundant_robot_stays_closer_to_the_previous_solution_with_pdq_than_without_a_cost():
    robot = uniform_robot(6)
    pdq, ij = IkSolver(robot), IkSolver(robot, SolverOptions(algorithm="sqp-htm"))
    rng = np.random.default_rng(9)
    x = _random_config(robot, rng, fraction=0.5)
    target = _target(robot, x + rng.normal(scale=0.02, size=x.size))
    moves = {"pdq": 0.0, "ij": 0.0}
    for name, solver in (("pdq", pdq), ("ij", ij)):
        solver.reset(x)
        result = solver.solve(target)
        assert result.status == SolveStatus.OK
        d = np.array(result.configuration()) - x
        d[1::2] = (d[1::2] + math.pi) % (2 * math.pi) - math.pi
        moves[name] = 0.5 * np.sum(d[0::2] ** 2) + np.sum(d[1::2] ** 2)  # the cost of Eq. 11
    assert moves["pdq"] <= moves["ij"] + 1e-12


def test_bending_limits_are_respected_for_targets_beyond_them():
    tight = robot_from_dict(
        {
            "id": "tight",
            "sections": [
                {
                    "length_mm": 55.0,
                    "max_bending_deg": 30.0,
                    "tendons": {"count": 3, "radius_mm": 5.0, "offset_deg": 0.0},
                }
            ]
            * 3,
        }
    )
    wide = uniform_robot(3)
    solver = IkSolver(tight)
    rng = np.random.default_rng(10)
    for _ in range(10):
        x = _random_config(wide, rng)
        x[0::2] = np.sign(x[0::2]) * np.maximum(np.abs(x[0::2]), 1.2)  # every section past 30 deg
        solver.reset()
        result = solver.solve(_target(wide, x))
        assert result.status in (SolveStatus.AT_BOUND, SolveStatus.UNREACHABLE, SolveStatus.NOT_CONVERGED)
        assert max(abs(t) for t in result.theta_rad) <= math.radians(30.0) + 1e-12
        assert all(math.isfinite(v) for v in result.values)


def test_target_far_outside_the_workspace_gives_best_effort_not_an_exception(paper_robot):
    solver = IkSolver(paper_robot)
    for target in ([500.0, 0.0, 0.0], [0.0, 0.0, 1e6], [0.0, -300.0, -300.0]):
        result = solver.solve(Pose(tuple(target)))
        assert result.status in (SolveStatus.UNREACHABLE, SolveStatus.AT_BOUND, SolveStatus.NOT_CONVERGED)
        assert all(math.isfinite(v) for v in result.values)
        pos, _ = kin.tip_pose(paper_robot, result.configuration())
        assert result.position_error_mm == pytest.approx(np.linalg.norm(pos - target), rel=1e-9)
        assert max(abs(t) for t in result.theta_rad) <= math.radians(100.0) + 1e-12


def test_target_sign_does_not_matter_q_and_minus_q_give_the_same_solution(paper_robot):
    rng = np.random.default_rng(11)
    x = _random_config(paper_robot, rng)
    target = _target(paper_robot, x)
    flipped = target.copy()
    flipped[3:] *= -1.0
    a, b = IkSolver(paper_robot), IkSolver(paper_robot)
    start = _nearby_start(paper_robot, x, rng)
    a.reset(start)
    b.reset(start)
    ra, rb = a.solve(target), b.solve(flipped)
    assert ra.status == rb.status == SolveStatus.OK
    assert ra.configuration() == pytest.approx(rb.configuration(), abs=1e-12)


def test_straight_target_is_solved_near_theta_zero_without_nan(paper_robot):
    solver = IkSolver(paper_robot)
    result = solver.solve(Pose((0.0, 0.0, 165.0)))
    assert result.status == SolveStatus.OK
    # near straight, tip error grows with theta^2: the tolerance leaves theta of order 1e-3 rad
    assert max(abs(t) for t in result.theta_rad) < 2e-3
    assert result.position_error_mm < TIP_TOL_MM and result.orientation_error_rad < ORIENT_TOL_RAD
    solver.reset([0.0] * 6)
    again = solver.solve(Pose((0.0, 0.0, 165.0)))
    assert again.status == SolveStatus.OK and all(math.isfinite(v) for v in again.values)


def test_phi_is_reported_wrapped_and_moves_the_short_way_across_pi(paper_robot):
    x = np.array([0.6, math.pi - 0.01, 0.5, math.pi - 0.02, 0.4, -math.pi + 0.01])
    moved = x.copy()
    moved[1::2] += 0.03  # crosses +pi for every section
    solver = IkSolver(paper_robot)
    solver.reset(x)
    result = solver.solve(_target(paper_robot, moved))
    assert result.status == SolveStatus.OK
    assert all(-math.pi < p <= math.pi for p in result.phi_rad)
    d = (np.array(result.phi_rad) - x[1::2] + math.pi) % (2 * math.pi) - math.pi
    assert np.max(np.abs(d)) < 0.2  # the short way: no turn of about 2 pi


def test_warm_start_carries_the_previous_solution(paper_robot):
    solver = IkSolver(paper_robot)
    result = solver.solve(Pose((10.0, 5.0, 150.0)))
    assert solver.configuration == pytest.approx(result.configuration(), abs=0)
    again = solver.solve(Pose((10.0, 5.0, 150.0)))
    assert again.iterations == 0 and again.status == SolveStatus.OK


def test_solve_raw_returns_codes_for_bad_numbers_without_raising(paper_robot):
    solver = IkSolver(paper_robot)
    assert solver.solve_raw([math.nan, 0, 150, 1, 0, 0, 0]) == SolveStatus.INVALID_NUMBER
    assert solver.solve_raw([0, 0, 150, 2.0, 0, 0, 0]) == SolveStatus.INVALID_QUATERNION
    assert solver.configuration == pytest.approx([INITIAL_GUESS_RAD] * 6)  # nothing lost


@pytest.mark.parametrize(
    "target,match",
    [
        ([math.nan, 0.0, 150.0, 1.0, 0.0, 0.0, 0.0], r"NaN or infinite"),
        ([0.0, math.inf, 150.0, 1.0, 0.0, 0.0, 0.0], r"NaN or infinite"),
        ([0.0, 0.0, 150.0, 1.5, 0.0, 0.0, 0.0], r"norm 1\.5, outside 1 \+/- 0\.001"),
        ([0.0, 0.0, 150.0], r"7 numbers"),
        ("not a pose", r"7 numbers"),
        (Pose((0.0, 0.0)), r"7 numbers"),
    ],
)
def test_malformed_targets_raise_named_errors(paper_robot, target, match):
    with pytest.raises(InvalidPoseError, match=match):
        IkSolver(paper_robot).solve(target)


def test_quaternion_within_tolerance_is_normalised(paper_robot):
    result = IkSolver(paper_robot).solve(Pose((5.0, 0.0, 160.0), (1.0005, 0.0, 0.0, 0.0)))
    assert result.status == SolveStatus.OK and result.orientation_error_rad < ORIENT_TOL_RAD


@pytest.mark.parametrize(
    "config,match",
    [
        ([0.0] * 5, r"must be 6 finite values"),
        ([math.nan] + [0.0] * 5, r"must be 6 finite values"),
        ([2.0, 0, 0, 0, 0, 0], r"theta_1 = 2 rad is outside \[-1\.74533, 1\.74533\] rad"),
    ],
)
def test_reset_rejects_bad_configurations(paper_robot, config, match):
    with pytest.raises(InvalidConfigurationError, match=match):
        IkSolver(paper_robot).reset(config)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"algorithm": "newton"}, r"algorithm = 'newton', allowed \('sqp-dq', 'sqp-htm', 'pinv-jacobian', "),
        ({"constraint": "product"}, r"constraint = 'product'"),
        (
            {"algorithm": "pinv-jacobian", "constraint": "division"},
            r"constraint = 'division' applies to 'sqp-dq' only",
        ),
        ({"dls_damping_mm": 0.0}, r"dls_damping_mm = 0\.0, allowed a finite number > 0"),
        ({"tol_constraint": 0.0}, r"tol_constraint = 0\.0, allowed a finite number > 0"),
        ({"tol_step_rad": math.inf}, r"tol_step_rad = inf"),
        ({"max_iterations": -1}, r"max_iterations = -1, allowed an integer in \[0, 100000\]"),
        ({"max_backtracks": 1.5}, r"max_backtracks = 1\.5"),
        ({"regularisation": 2.0}, r"regularisation = 2\.0, allowed \[0, 1\)"),
        ({"continuation_steps": 5000}, r"continuation_steps = 5000, allowed an integer in \[0, 1000\]"),
        ({"max_evaluations": -3}, r"max_evaluations = -3, allowed an integer in \[0, 10000000\]"),
    ],
)
def test_bad_options_raise_named_errors(kwargs, match):
    with pytest.raises(SolverOptionsError, match=match):
        SolverOptions(**kwargs)


def test_defaults_are_the_papers_tolerances():
    opts = SolverOptions()
    assert (opts.tol_optimality, opts.tol_step_rad, opts.tol_constraint) == (5e-5, 5e-4, 1e-6)
    assert (opts.weight_theta, opts.weight_phi) == (0.5, 1.0)


def test_iteration_cap_without_the_fallbacks_is_reported_as_not_converged(paper_robot):
    options = SolverOptions(max_iterations=1, restore=False, restarts=0)
    result = IkSolver(paper_robot, options).solve(Pose((19.8, 0.0, 148.5)))
    assert result.status == SolveStatus.NOT_CONVERGED and result.iterations == 1
    assert result.residual > options.tol_constraint


def test_an_answer_that_meets_the_tolerance_is_ok_however_it_was_found(paper_robot):
    # one SQP step cannot reach it; the restoration from the warm start can, within its own cap
    target = Pose((19.8, 0.0, 148.5))
    result = IkSolver(paper_robot, SolverOptions(max_iterations=1, restarts=0)).solve(target)
    assert result.status == SolveStatus.OK and result.residual <= 1e-6
    _assert_reaches(paper_robot, result, np.array(target.as_tuple()))


def test_continuation_rescues_a_far_jump_that_the_direct_attempt_misses():
    # seed chosen as one such jump (measured: continuation rescues about 1 in 3 at 30 iterations)
    robot = uniform_robot(6)
    rng = np.random.default_rng(22)
    x = _random_config(robot, rng, fraction=0.5)
    target = _target(robot, x)
    paper_only = dict(max_iterations=30, restore=False, restarts=0)
    direct = IkSolver(robot, SolverOptions(continuation_steps=0, **paper_only)).solve(target)
    fallback = IkSolver(robot, SolverOptions(continuation_steps=16, **paper_only)).solve(target)
    assert direct.status != SolveStatus.OK
    _assert_reaches(robot, fallback, target)


def test_an_evaluation_budget_bounds_the_work_of_a_whole_search(paper_robot):
    # the tip pointing down at 0.9 L: within reach, but no configuration within the limits gets there
    target = Pose((0.0, 0.0, 0.9 * 165.0), (0.0, 1.0, 0.0, 0.0))
    opts = SolverOptions(max_evaluations=300)
    result = IkSolver(paper_robot, opts).solve(target)
    assert result.status != SolveStatus.OK
    assert result.evaluations <= 300 + opts.max_backtracks + 2
    unlimited = IkSolver(paper_robot).solve(target)
    assert unlimited.evaluations > result.evaluations


def test_compiled_forward_kinematics_matches_python(paper_robot):
    solver = IkSolver(paper_robot)
    rng = np.random.default_rng(12)
    for _ in range(20):
        x = _random_config(paper_robot, rng)
        assert solver.forward_dq(x) == pytest.approx(kin.forward_dq(paper_robot, x), abs=1e-12)


@pytest.mark.parametrize("n", [1, 3, 6, 12])
def test_ok_answers_stay_within_the_published_ok_tolerances(n):
    from pdqik.server.core.solver import ok_tolerances

    robot = uniform_robot(n)
    solver = IkSolver(robot)
    tol = ok_tolerances(solver.options, robot.total_length_mm)
    rng = np.random.default_rng(77 + n)
    worst_pos = worst_ori = 0.0
    for _ in range(40):
        x = _random_config(robot, rng)
        solver.reset(_nearby_start(robot, x, rng))
        result = solver.solve(_target(robot, x))
        if result.status != SolveStatus.OK:
            continue
        pos, quat = kin.tip_pose(robot, result.configuration())  # our own FK, not the solver's
        want = _target(robot, x)
        worst_pos = max(worst_pos, float(np.linalg.norm(pos - want[:3])))
        worst_ori = max(worst_ori, _angle_between(quat, want[3:]))
        assert result.position_error_mm <= tol.position_mm
        assert result.orientation_error_rad <= tol.orientation_rad
    assert worst_pos <= tol.position_mm * 1.01 and worst_ori <= tol.orientation_rad * 1.01


def _angle_between(q, p) -> float:
    """The rotation angle between unit quaternions q and p (w first), rad, exact near 0: 2 atan2 of
    the vector and scalar parts of conj(p) q (acos of their dot loses digits below 1e-8 rad)."""
    w1, x1, y1, z1 = (float(v) for v in p)
    w2, x2, y2, z2 = (float(v) for v in q)
    w = w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2
    v = (
        w1 * x2 - x1 * w2 - y1 * z2 + z1 * y2,
        w1 * y2 + x1 * z2 - y1 * w2 - z1 * x2,
        w1 * z2 - x1 * y2 + y1 * x2 - z1 * w2,
    )
    return 2.0 * math.atan2(math.sqrt(sum(c * c for c in v)), abs(w))


@pytest.mark.parametrize(
    "position",
    [(1e300, 0.0, 0.0), (0.0, 0.0, -1e300), (1e200, 1e200, -1e200), (1e155, 0.0, 0.0), (3e4, -2e4, 1e4)],
)
def test_finite_coordinates_far_beyond_reach_are_unreachable_with_their_distance(paper_robot, position):
    solver = IkSolver(paper_robot)
    result = solver.solve(Pose(position))
    assert result.status == SolveStatus.UNREACHABLE
    assert all(math.isfinite(v) for v in result.values)
    assert max(abs(t) for t in result.theta_rad) <= math.radians(100.0) + 1e-12
    tip, _ = kin.tip_pose(paper_robot, result.configuration())
    want = math.hypot(*(float(t) - p for t, p in zip(tip, position, strict=True)))
    assert result.position_error_mm == pytest.approx(want, rel=1e-9)
