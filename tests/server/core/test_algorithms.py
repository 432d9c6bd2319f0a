"""Every algorithm of the compiled solver, by name: the paper's IJ (pseudo-inverse Jacobian) and
Buss's damped least squares on the HTM model beside PDQ, with the real generated solver."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pdqik.common.target_paths import circle
from pdqik.server.core import algorithms as alg
from pdqik.server.core import kinematics as kin
from pdqik.server.core.dual_quaternion import rotation_angle_rad
from pdqik.server.core.errors import SolverOptionsError
from pdqik.server.core.robot import uniform_robot
from pdqik.server.core.search import random_configuration
from pdqik.server.core.solver import IkSolver, SolverOptions, SolveStatus

TIP_TOL_MM = 1e-5
ORIENT_TOL_RAD = 1e-6
ALONE = {"restore": False, "restarts": 0, "continuation_steps": 0}  # the iteration on its own


def _target(robot, x):
    pos, quat = kin.tip_pose(robot, x)
    return np.r_[pos, quat]


def _nearby(robot, x, rng, scale=0.05):
    start = x + rng.normal(scale=scale, size=x.size)
    limits = np.array(robot.max_bending_rad())
    start[0::2] = np.clip(start[0::2], -limits, limits)
    return start


def _solvers(robot, names=alg.JACOBIAN_ALGORITHMS, **options):
    first = IkSolver(robot, SolverOptions(algorithm=names[0], **options))
    return [first] + [
        IkSolver(robot, SolverOptions(algorithm=a, **options), build=first.build_info) for a in names[1:]
    ]


def test_every_algorithm_has_a_mode_a_description_and_a_label():
    modes = [alg.mode_of(a) for a in alg.ALGORITHMS]
    assert modes == [0, 2, 3, 4] and alg.mode_of(alg.SQP_DQ, "division") == 1
    assert set(alg.DESCRIPTIONS) == set(alg.LABELS) == set(alg.ALGORITHMS)


def test_an_unknown_algorithm_or_a_constraint_it_does_not_have_is_a_named_error():
    with pytest.raises(SolverOptionsError, match=r"algorithm = 'ij', allowed"):
        alg.mode_of("ij")
    with pytest.raises(SolverOptionsError, match=r"'dls-jacobian' iterates on the HTM pose error"):
        alg.mode_of(alg.DLS_JACOBIAN, "division")


@pytest.mark.parametrize("n", [1, 2, 3, 4, 6, 12])
def test_the_jacobian_algorithms_reach_reachable_poses_from_nearby_warm_starts(n):
    robot = uniform_robot(n)
    rng = np.random.default_rng(500 + n)
    solvers = _solvers(robot, **ALONE)
    for _ in range(12):
        x = random_configuration(robot, rng, fraction=0.9)
        start, target = _nearby(robot, x, rng), _target(robot, x)
        for solver in solvers:
            solver.reset(start)
            result = solver.solve(target)
            assert result.status == SolveStatus.OK, (solver.options.algorithm, result)
            pos, quat = kin.tip_pose(robot, result.configuration())  # our own FK, not the solver's
            assert np.linalg.norm(pos - target[:3]) < TIP_TOL_MM
            assert rotation_angle_rad(quat, target[3:]) < ORIENT_TOL_RAD
            assert result.residual <= solver.options.tol_constraint


def test_answers_respect_the_bending_limits_for_targets_beyond_them():
    tight = uniform_robot(3, max_bending_deg=30.0)
    wide = uniform_robot(3)
    rng = np.random.default_rng(11)
    solvers = _solvers(tight, **ALONE)
    for _ in range(8):
        x = random_configuration(wide, rng)
        x[0::2] = np.sign(x[0::2]) * np.maximum(np.abs(x[0::2]), 1.2)  # every section past 30 deg
        for solver in solvers:
            solver.reset()
            result = solver.solve(_target(wide, x))
            assert result.status != SolveStatus.OK
            assert max(abs(t) for t in result.theta_rad) <= math.radians(30.0) + 1e-12
            assert all(math.isfinite(v) for v in result.values)


def test_a_target_just_past_a_bending_limit_ends_at_bound_at_the_limit():
    tight, wide = uniform_robot(3, max_bending_deg=30.0), uniform_robot(3)
    limit = math.radians(30.0)
    x = np.array([1.05 * limit, 0.3, 0.2, 1.0, -0.1, -0.5])  # section 1 bent 5 % past its limit
    start = x.copy()
    start[0] = limit
    for solver in _solvers(tight, alg.ALGORITHMS, **ALONE):  # the SQPs too: AT_BOUND, not the cap
        solver.reset(start)
        result = solver.solve(_target(wide, x))
        assert result.status == SolveStatus.AT_BOUND and result.at_bound_mask == 1
        assert result.theta_rad[0] == pytest.approx(limit, abs=1e-12)
        assert result.iterations < solver.options.max_iterations  # it stops when no step helps


def test_seeded_random_far_targets_stay_within_the_limits_and_are_ok_only_when_reached(paper_robot):
    rng = np.random.default_rng(12)
    limit = math.radians(100.0)
    for solver in _solvers(paper_robot, **ALONE):
        for _ in range(15):
            target = _target(paper_robot, random_configuration(paper_robot, rng))
            solver.reset(random_configuration(paper_robot, rng))
            result = solver.solve(target)
            assert max(abs(t) for t in result.theta_rad) <= limit + 1e-12
            pos, quat = kin.tip_pose(paper_robot, result.configuration())
            error = np.linalg.norm(pos - target[:3])
            if result.status == SolveStatus.OK:
                assert error < TIP_TOL_MM and rotation_angle_rad(quat, target[3:]) < ORIENT_TOL_RAD
            else:
                assert result.residual > solver.options.tol_constraint


@pytest.mark.parametrize("n", [3, 6])
def test_pinv_and_dls_follow_the_papers_circle_to_pdqs_tip(n):
    robot = uniform_robot(n)
    path = circle(robot.total_length_mm, step_mm=0.5)
    solvers = _solvers(robot, (alg.SQP_DQ, *alg.JACOBIAN_ALGORITHMS), **ALONE)
    for pose in path.poses():
        results = [solver.solve(pose) for solver in solvers]
        for result in results:
            assert result.status == SolveStatus.OK
        tips = np.array([r.tip_position_mm for r in results])
        assert np.max(np.abs(tips - tips[0])) < 2 * TIP_TOL_MM  # the same tip as PDQ's
        assert np.max(np.abs(tips[:, :] - pose[:3])) < TIP_TOL_MM


def test_the_iteration_cap_bounds_the_work_and_is_reported_as_not_converged(paper_robot):
    for solver in _solvers(paper_robot, max_iterations=1, **ALONE):
        result = solver.solve(_target(paper_robot, [0.6, 0.2, -0.4, 1.0, 0.5, -2.0]))
        assert result.status == SolveStatus.NOT_CONVERGED and result.iterations == 1
        assert result.residual > solver.options.tol_constraint


def test_an_evaluation_budget_bounds_the_work_whatever_the_iteration_cap(paper_robot):
    target = _target(paper_robot, [1.2, 0.2, -1.4, 1.0, 1.5, -2.0])
    for solver in _solvers(paper_robot, max_evaluations=7, max_iterations=1000, **ALONE):
        result = solver.solve(target)
        assert result.evaluations <= 7
        assert result.status in (SolveStatus.OK, SolveStatus.NOT_CONVERGED, SolveStatus.AT_BOUND)


def test_the_same_request_gets_the_same_answer_from_a_second_solver(paper_robot):
    rng = np.random.default_rng(13)
    targets = [_target(paper_robot, random_configuration(paper_robot, rng, 0.5)) for _ in range(5)]
    for name in alg.JACOBIAN_ALGORITHMS:
        a, b = _solvers(paper_robot, (name, name))
        assert [a.solve(t).values for t in targets] == [b.solve(t).values for t in targets]


def test_a_larger_damping_takes_more_iterations_to_the_same_target(paper_robot):
    x = np.array([0.6, 0.2, -0.4, 1.0, 0.5, -2.0])
    target = _target(paper_robot, x)
    iterations = []
    for damping in (0.01, 3.0):
        solver = IkSolver(
            paper_robot, SolverOptions(algorithm=alg.DLS_JACOBIAN, dls_damping_mm=damping, **ALONE)
        )
        solver.reset(x + 0.05)
        result = solver.solve(target)
        assert result.status == SolveStatus.OK
        iterations.append(result.iterations)
    assert iterations[0] < iterations[1]


def test_the_search_gives_the_jacobian_algorithms_further_starts(paper_robot):
    # from the straight robot a far target with roll is out of first-order reach: further starts
    # (the search, each run with the algorithm's own iteration) find it where the warm start fails
    rng = np.random.default_rng(14)
    for name in alg.JACOBIAN_ALGORITHMS:
        alone = IkSolver(paper_robot, SolverOptions(algorithm=name, **ALONE))
        searching = IkSolver(paper_robot, SolverOptions(algorithm=name, restore=False, continuation_steps=0))
        gained = 0
        for _ in range(10):
            target = _target(paper_robot, random_configuration(paper_robot, rng, 0.8))
            alone.reset()
            searching.reset()
            first, second = alone.solve(target), searching.solve(target)
            assert second.status == SolveStatus.OK or first.status != SolveStatus.OK
            gained += first.status != SolveStatus.OK and second.status == SolveStatus.OK
        assert gained >= 1
