"""SBS as Eq. 14 prints it and in the squared form the paper's values follow (pdqik.bench.paper.sbs)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pdqik.bench.paper import evaluation as ev
from pdqik.bench.paper import sbs
from pdqik.bench.paper.plan import PLAN_PATHS, build_path
from pdqik.common import target_paths as paths
from pdqik.server.core.robot import uniform_robot
from pdqik.server.core.solver import IkSolver, SolverOptions


def test_smoothness_gives_all_three_forms_and_nan_where_steps_are_too_few():
    theta = np.array([[0.0], [0.1], [0.3]])
    phi = np.array([[0.0], [0.0], [0.0]])
    got = sbs.smoothness(theta, phi)
    assert got.eq14 == pytest.approx((0.1 + 0.2) / 2)
    assert got.squared == pytest.approx((0.01 + 0.04) / 2)
    assert got.squared_without_first_step == pytest.approx(0.04)
    two = sbs.smoothness(theta[:2], phi[:2])
    assert math.isfinite(two.squared) and math.isnan(two.squared_without_first_step)
    assert all(math.isnan(v) for v in vars(sbs.smoothness(theta[:1], phi[:1])).values())


def test_paths_starting_on_the_z_axis_are_the_ones_compared_without_their_first_step():
    for name in PLAN_PATHS:
        start = build_path(name, 165.0, 1.0).positions_mm[0]
        on_axis = math.hypot(start[0], start[1]) < 1e-9
        assert (name in sbs.PHI_FREE_START_PATHS) == on_axis, name
        assert sbs.compared_field(name) == (sbs.WITHOUT_FIRST if on_axis else sbs.SQUARED)


def test_paper_value_scales_with_the_step_squared_or_linearly():
    assert sbs.paper_at_step(7.53e-7, 0.01) == 7.53e-7
    assert sbs.paper_at_step(7.53e-7, 0.5) == pytest.approx(7.53e-7 * 2500)
    assert sbs.paper_at_step(7.53e-7, 0.5, power=1) == pytest.approx(7.53e-7 * 50)


def test_squared_floor_is_met_by_equal_steps_and_exceeded_by_any_others():
    rng = np.random.default_rng(7)
    steps = 300
    equal = np.linspace(0.0, 2 * math.pi, steps + 1)
    turns = sbs.phi_turns(equal[:, None])
    assert turns[0] == pytest.approx(1.0)
    floor = sbs.squared_floor(turns, steps)
    theta = np.zeros((steps + 1, 1))
    assert sbs.smoothness(theta, equal[:, None]).squared == pytest.approx(floor)
    for _ in range(5):  # the same full turn in unequal steps costs more
        cuts = np.sort(rng.uniform(0.0, 2 * math.pi, steps - 1))
        uneven = np.concatenate([[0.0], cuts, [2 * math.pi]])[:, None]
        assert sbs.smoothness(theta, uneven).squared > floor
    assert sbs.eq14_floor(np.ones(3), steps) == pytest.approx(2 * math.pi / steps)


def test_the_paper_circle_value_sits_under_the_floor_at_its_step_and_implies_a_longer_path():
    steps = len(paths.circle(165.0, 0.01)) - 1
    assert steps == 12441
    floor = sbs.squared_floor(np.ones(3), steps)
    assert floor == pytest.approx(7.65e-7, rel=2e-3)
    implied = sbs.implied_steps(7.53e-7, np.ones(3))
    assert sbs.squared_floor(np.ones(3), implied) == pytest.approx(7.53e-7)
    assert 12_500 < implied < 12_600


def test_a_real_pdq_run_along_the_circle_sits_on_its_floor():
    robot = uniform_robot(3)
    path = paths.circle(robot.total_length_mm, step_mm=0.5)
    trace = ev.track_path(IkSolver(robot, SolverOptions()), path, 60.0)
    theta, phi = trace.outputs[:, 0:6:2], trace.outputs[:, 1:6:2]
    turns = sbs.phi_turns(phi)
    np.testing.assert_allclose(turns, 1.0, atol=1e-9)  # every section's phi turns once
    got = sbs.smoothness(theta, phi).squared
    assert got == pytest.approx(sbs.squared_floor(turns, len(path) - 1), rel=0.01)
