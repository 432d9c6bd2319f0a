"""The search for a solution when the warm start's attempts fail, and the best effort when none
exists; every answer judged with the homogeneous-transform kinematics (Eq. 1-3), not the solver's
generated code."""

from __future__ import annotations

import math

import numpy as np
import pytest
from robot_samples import pose_of, tip_errors

from pdqik.proto.pose import Pose
from pdqik.server.core import kinematics as kin
from pdqik.server.core.robot import load_robot, uniform_robot
from pdqik.server.core.search import Search, pose_error_mm, random_configuration, turned
from pdqik.server.core.solver import IkSolver, SolverOptions, SolveStatus

TIP_TOL_MM = 1e-4
ORIENT_TOL_RAD = 1e-4


@pytest.fixture(scope="module")
def robots(robots_dir):
    return {
        "3": uniform_robot(3),
        "4": uniform_robot(4),
        "6": uniform_robot(6),
        "12": uniform_robot(12),
        "unequal4": load_robot(robots_dir / "unequal4.toml"),
    }


def test_turning_every_phi_turns_the_whole_robot_about_the_base_z_axis(paper_robot):
    rng = np.random.default_rng(3)
    x = random_configuration(paper_robot, rng)
    a = 0.7
    before, after = kin.forward_transforms(paper_robot, x), kin.forward_transforms(paper_robot, turned(x, a))
    rz = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    for b, t in zip(before, after, strict=True):
        assert np.allclose(rz @ b[:3, 3], t[:3, 3], atol=1e-12)
        assert np.allclose(rz @ b[:3, :3] @ rz.T, t[:3, :3], atol=1e-12)


@pytest.mark.parametrize("name", ["3", "4", "6", "12", "unequal4"])
@pytest.mark.parametrize("start", ["straight", "warm"])
def test_seeded_far_jumps_are_all_reached_and_every_ok_is_true(robots, name, start):
    robot = robots[name]
    solver = IkSolver(robot)
    rng = np.random.default_rng(7 + len(name))
    for _ in range(25):
        target = pose_of(robot, random_configuration(robot, rng))
        warm = random_configuration(robot, rng)
        solver.reset(None if start == "straight" else warm)
        result = solver.solve(target)
        dp, da = tip_errors(robot, np.array(result.configuration()), target)
        assert result.status == SolveStatus.OK, (result, dp, da)
        assert dp < TIP_TOL_MM and da < ORIENT_TOL_RAD
        assert all(
            abs(t) <= m + 1e-12 for t, m in zip(result.theta_rad, robot.max_bending_rad(), strict=True)
        )


def test_the_search_finds_a_jump_the_local_attempts_miss(paper_robot):
    solver = IkSolver(paper_robot, SolverOptions(restarts=0))
    rng = np.random.default_rng(11)
    for _ in range(200):  # the first jump that the warm start's own attempts miss
        target, warm = (
            pose_of(paper_robot, random_configuration(paper_robot, rng)),
            random_configuration(paper_robot, rng),
        )
        solver.reset(warm)
        if solver.solve_raw(target) != SolveStatus.OK:
            break
    else:
        pytest.fail("every jump was reached from its warm start: nothing left for the search")
    search = Search(solver, warm, restarts=24, seed=0)
    assert search.run()
    assert search.found and search.finish() == SolveStatus.OK
    dp, da = tip_errors(paper_robot, np.array(solver.configuration), target)
    assert dp < TIP_TOL_MM and da < ORIENT_TOL_RAD
    assert solver.result_of(SolveStatus.OK).evaluations > 0


def test_a_search_is_anytime_and_deterministic_for_a_seed(paper_robot):
    target = Pose((0.0, 0.0, 0.9 * 165.0), (0.0, 1.0, 0.0, 0.0))  # tip pointing down: out of reach
    outcomes = []
    for _ in range(2):
        solver = IkSolver(paper_robot, SolverOptions(restarts=0))
        solver.reset()
        solver.solve_raw(target)
        search = Search(solver, solver.configuration, restarts=6, seed=5)
        steps = 0
        while not search.run(max_starts=1):
            steps += 1
            assert steps < 20
        # the target is on the base axis, where an azimuth is undefined: no turned starts, 6 random
        assert search.exhausted and not search.found and search.starts_tried == 6
        outcomes.append((search.finish(), solver.configuration))
    assert outcomes[0] == outcomes[1]


def test_the_best_effort_is_the_offline_multi_start_optimum_of_the_stated_pose_error(paper_robot):
    length = paper_robot.total_length_mm
    target = np.array([0.0, 0.0, 0.9 * length, 0.0, 1.0, 0.0, 0.0])  # tip pointing down at 0.9 L
    solver = IkSolver(paper_robot)
    solver.reset()
    online = solver.solve(target)
    assert online.status in (SolveStatus.AT_BOUND, SolveStatus.NOT_CONVERGED)
    e_online = pose_error_mm(*tip_errors(paper_robot, np.array(online.configuration()), target), length)
    # offline: ten times the starts, each from a seeded random configuration
    offline = IkSolver(paper_robot, SolverOptions(restarts=0))
    offline.solve_raw(target)
    search = Search(offline, offline.configuration, restarts=240, seed=99)
    search.run()
    search.finish()
    e_offline = pose_error_mm(*tip_errors(paper_robot, np.array(offline.configuration), target), length)
    assert e_online <= e_offline * (1 + 1e-3) + 1e-6, (e_online, e_offline)
    assert 80.0 < e_online < 200.0  # the issue measured about 85 mm / 12 deg as the best within the limits
    # and no small move within the limits improves it (checked with the independent kinematics)
    rng = np.random.default_rng(1)
    x0, limits = np.array(online.configuration()), np.array(paper_robot.max_bending_rad())
    for _ in range(300):
        x = x0 + rng.normal(scale=1e-3, size=x0.size)
        x[0::2] = np.clip(x[0::2], -limits, limits)
        assert pose_error_mm(*tip_errors(paper_robot, x, target), length) >= e_online * (1 - 1e-6)


@pytest.mark.parametrize(
    "target, why",
    [
        (Pose((0.0, 0.0, 300.0)), "farther than the robot is long"),
        (Pose((0.0, 60.0, 100.0), (0.0, 0.0, 0.0, 1.0)), "turned by pi about z only: tip axis unchanged"),
    ],
)
def test_unreachable_is_said_only_with_a_certificate(paper_robot, target, why):
    result = IkSolver(paper_robot).solve(target)
    if why.startswith("farther"):
        assert result.status == SolveStatus.UNREACHABLE
    else:  # within the reach sphere, tip axis along Z: no certificate, so never UNREACHABLE
        assert result.status != SolveStatus.UNREACHABLE


def test_a_tip_turned_beyond_the_sum_of_the_bending_limits_is_certainly_unreachable():
    robot = uniform_robot(2, max_bending_deg=60.0)  # at most 120 deg of turn
    down = Pose((0.0, 0.0, 50.0), (0.0, 1.0, 0.0, 0.0))  # 180 deg from the base axis
    result = IkSolver(robot).solve(down)
    assert result.status == SolveStatus.UNREACHABLE and result.evaluations > 0
