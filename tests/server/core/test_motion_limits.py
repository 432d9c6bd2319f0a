"""The compiled motion limits (csrc/pdq_motion.c, through IkSolver.limit and track_step): never
faster than the robot's cable and bending limits, continuous, the goal itself once within reach of
one step, and no more time granted than the cap. Cables are checked with the Python tendon model
(core/tendons.py), not the compiled limiter's own arithmetic."""

from __future__ import annotations

import ctypes
import itertools
import math
from typing import NamedTuple

import numpy as np
import pytest

from pdqik.server.core.layout import LIMIT_INFO, LIMITS, TRACK_OFFSET, TRACK_SIZE
from pdqik.server.core.robot import MotionLimits, load_robot, uniform_robot
from pdqik.server.core.search import random_configuration
from pdqik.server.core.solver import IkSolver
from pdqik.server.core.tendons import bending_vectors, cable_displacements_mm

ONE_PERIOD_S = 0.001


def _cables(robot, x):
    return np.concatenate([np.array(row) for row in cable_displacements_mm(robot, x)])


def _bending(x):
    return bending_vectors(x).reshape(-1, 2)


def _doubles(values):
    values = [float(v) for v in values]
    return (ctypes.c_double * len(values))(*values)


class Step(NamedTuple):
    configuration: tuple[float, ...]
    limited: bool
    share: float
    cable_change_mm: float
    bending_change_rad: float


class Limiter:
    """One step of pdq_limit at a time, from Python values."""

    def __init__(self, solver, limits=None):
        self.solver, self.limits = solver, limits or solver.robot.motion

    def step(self, previous, goal, dt_s):
        lim = _doubles([self.limits.max_cable_speed_mm_s, self.limits.max_bending_speed_rad_s, dt_s])
        assert len(lim) == len(LIMITS)
        out, info = _doubles([0.0] * len(previous)), _doubles([0.0] * len(LIMIT_INFO))
        share = self.solver.limit(lim, _doubles(previous), _doubles(goal), out, info)
        return Step(tuple(out), share < 1.0, share, info[1], info[2])


@pytest.fixture(scope="module", params=["paper3", "unequal4"])
def robot(request, robots_dir):
    return load_robot(robots_dir / f"{request.param}.toml")


@pytest.fixture(scope="module")
def limiter(robot):
    return Limiter(IkSolver(robot))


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


def _granted_step(solver, previous, goal, dt_s, max_dt_s=ONE_PERIOD_S):
    """What pdq_track_step sends from ``previous`` after ``dt_s``, the goal in the output buffer."""
    state = _doubles([0.0] * TRACK_SIZE)
    motion = solver.robot.motion
    for name, value in (
        ("cable_mm_s", motion.max_cable_speed_mm_s),
        ("bending_rad_s", motion.max_bending_speed_rad_s),
        ("max_dt_s", max_dt_s),
        ("max_period_s", 0.1),
        ("dt_s", dt_s),
    ):
        state[TRACK_OFFSET[name]] = value
    solver.adopt([*goal, *solver.raw_output()[len(goal) :]])
    sent, info = _doubles(previous), _doubles([0.0] * len(LIMIT_INFO))
    solver.track_step(state, sent, info)
    return tuple(sent)


def test_time_steps_are_capped_so_a_stall_never_buys_a_jump(robot, limiter):
    rng = np.random.default_rng(6)
    solver = limiter.solver
    prev, goal = random_configuration(robot, rng), random_configuration(robot, rng)
    after_a_stall = _granted_step(solver, prev, goal, dt_s=2.0)
    one_period = _granted_step(solver, prev, goal, dt_s=ONE_PERIOD_S)
    assert after_a_stall == one_period == limiter.step(prev, goal, ONE_PERIOD_S).configuration
    assert _granted_step(solver, prev, goal, dt_s=-1.0) == one_period  # unknown: one cap's worth
    assert _granted_step(solver, prev, goal, dt_s=0.0) == tuple(prev)  # no time, no motion


def test_a_section_through_straight_keeps_its_sign_and_moves_continuously():
    robot = uniform_robot(1)
    limiter = Limiter(IkSolver(robot), MotionLimits(1e6, 1.0))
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
