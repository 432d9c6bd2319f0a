"""The motion limiter: never faster than the robot's cable and bending limits, continuous, and the
goal itself once within reach of one step. Cables are checked with the Python tendon model, not
the compiled limiter's own arithmetic."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from pdqik.server.core.errors import InvalidConfigurationError
from pdqik.server.core.motion import DEFAULT_MAX_DT_S, MotionLimiter
from pdqik.server.core.robot import MotionLimits, load_robot, uniform_robot
from pdqik.server.core.search import random_configuration
from pdqik.server.core.solver import IkSolver
from pdqik.server.core.tendons import cable_displacements_mm


def _cables(robot, x):
    return np.concatenate([np.array(row) for row in cable_displacements_mm(robot, x)])


def _bending(x):
    x = np.asarray(x)
    return np.stack([x[0::2] * np.cos(x[1::2]), x[0::2] * np.sin(x[1::2])], axis=1)


@pytest.fixture(scope="module", params=["paper3", "unequal4"])
def robot(request, robots_dir):
    return load_robot(robots_dir / f"{request.param}.toml")


@pytest.fixture(scope="module")
def limiter(robot):
    return MotionLimiter(IkSolver(robot))


def test_a_step_towards_any_goal_stays_within_both_limits(robot, limiter):
    rng = np.random.default_rng(4)
    dt = 0.001
    max_cable = robot.motion.max_cable_speed_mm_s * dt
    max_bend = robot.motion.max_bending_speed_rad_s * dt
    for _ in range(300):
        prev, goal = random_configuration(robot, rng), random_configuration(robot, rng)
        step = limiter.step(prev, goal, dt)
        cable = np.max(np.abs(_cables(robot, step.configuration) - _cables(robot, prev)))
        bend = np.max(np.linalg.norm(_bending(step.configuration) - _bending(prev), axis=1))
        assert cable <= max_cable * (1 + 1e-9) and bend <= max_bend * (1 + 1e-9)
        assert step.limited and 0.0 <= step.share < 1.0
        assert step.cable_change_mm == pytest.approx(cable, rel=1e-6, abs=1e-12)
        assert max(step.cable_change_mm / max_cable, step.bending_change_rad / max_bend) == pytest.approx(1.0)
        limits = np.array(robot.max_bending_rad())
        assert np.all(np.abs(np.array(step.configuration)[0::2]) <= limits + 1e-12)


def test_a_far_goal_is_reached_along_a_straight_bending_line_in_as_many_steps_as_the_limits_need(
    robot, limiter
):
    rng = np.random.default_rng(8)
    prev, goal = random_configuration(robot, rng), random_configuration(robot, rng)
    dt = 0.001
    need = max(
        np.max(np.abs(_cables(robot, goal) - _cables(robot, prev)))
        / (robot.motion.max_cable_speed_mm_s * dt),
        np.max(np.linalg.norm(_bending(goal) - _bending(prev), axis=1))
        / (robot.motion.max_bending_speed_rad_s * dt),
    )
    x, steps, path = prev, 0, [_bending(prev)]
    while True:
        step = limiter.step(x, goal, dt)
        x, steps = np.array(step.configuration), steps + 1
        path.append(_bending(x))
        if not step.limited:
            break
        assert steps < 10 * need
    assert steps == math.ceil(need - 1e-9)
    assert np.array_equal(x, goal)  # the goal's own numbers once reached
    # every intermediate bending vector lies on the segment from the start to the goal
    b0, b1 = path[0], path[-1]
    for b in path[1:-1]:
        for i in range(robot.n_sections):
            d, e = b1[i] - b0[i], b[i] - b0[i]
            assert abs(d[0] * e[1] - d[1] * e[0]) <= 1e-9 * (1 + np.linalg.norm(d) ** 2)


def test_a_goal_within_one_step_is_published_as_it_is(limiter, robot):
    rng = np.random.default_rng(2)
    prev = random_configuration(robot, rng)
    goal = prev + 1e-6
    step = limiter.step(prev, goal, 0.001)
    assert not step.limited and step.share == 1.0 and step.configuration == tuple(goal)


def test_time_steps_are_capped_so_a_stall_never_buys_a_jump(robot, limiter):
    rng = np.random.default_rng(6)
    prev, goal = random_configuration(robot, rng), random_configuration(robot, rng)
    after_a_stall = limiter.step(prev, goal, dt_s=2.0)
    one_period = limiter.step(prev, goal, dt_s=DEFAULT_MAX_DT_S)
    assert after_a_stall.configuration == one_period.configuration
    assert limiter.step(prev, goal, dt_s=-1.0).configuration == tuple(prev)  # no time, no motion


def test_a_section_through_straight_keeps_its_sign_and_moves_continuously():
    robot = uniform_robot(1)
    limiter = MotionLimiter(IkSolver(robot), MotionLimits(1e6, 1.0))
    x = np.array([0.3, 0.5])
    goal = np.array([0.3, 0.5 + math.pi])  # the same plane, bent the other way: through straight
    thetas = []
    for _ in range(1000):
        step = limiter.step(x, goal, 0.001)
        x = np.array(step.configuration)
        thetas.append(x[0])
        if not step.limited:
            break
    assert np.allclose(x, goal)
    assert all(abs(b - a) <= 0.001 + 1e-12 for a, b in itertools.pairwise(thetas))


def test_bad_configurations_and_time_steps_are_named_errors(limiter, robot):
    x = [0.0] * (2 * robot.n_sections)
    with pytest.raises(InvalidConfigurationError, match=r"goal configuration must be \d+ finite values"):
        limiter.step(x, [math.nan] * len(x))
    with pytest.raises(InvalidConfigurationError, match=r"previous configuration must be \d+ finite values"):
        limiter.step(x[:-1], x)
    with pytest.raises(InvalidConfigurationError, match=r"max_dt_s = 0, allowed \(0, 1\] s"):
        MotionLimiter(IkSolver(robot), max_dt_s=0)
