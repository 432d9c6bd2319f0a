"""The HTM model of the Jacobian baselines: its tip is the transform chain's, its error rows vanish
exactly at the target and measure position and rotation in mm, its Jacobian is the rows' derivative."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pdqik.server.core import htm_model
from pdqik.server.core import kinematics as kin
from pdqik.server.core.robot import uniform_robot


def _random_config(robot, rng):
    x = rng.uniform(-1.0, 1.0, 2 * robot.n_sections) * math.radians(100.0)
    x[1::2] = rng.uniform(-math.pi, math.pi, robot.n_sections)
    return x


def _target_of(robot, x):
    t = kin.forward_transforms(robot, x)[-1]
    return htm_model.flatten(t[:3, :3].tolist(), t[:3, 3].tolist())


def _rz(a):
    return np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("n", [1, 3, 6, 12])
def test_the_generated_tip_is_the_transform_chain_of_eq1_to_eq3(n):
    robot = uniform_robot(n)
    f = htm_model.htm_function(robot)
    rng = np.random.default_rng(20 + n)
    for _ in range(20):
        x = _random_config(robot, rng)
        tip = np.array(f(x, np.zeros(12))[0]).ravel()
        assert tip == pytest.approx(_target_of(robot, x), abs=1e-12)


def test_the_target_layout_is_r_column_by_column_then_the_position():
    rot = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]
    assert htm_model.flatten(rot, [10.0, 11.0, 12.0]) == [1, 4, 7, 2, 5, 8, 3, 6, 9, 10, 11, 12]
    assert len(htm_model.TARGET_LAYOUT) == 12 and htm_model.TARGET_LAYOUT[1] == "r10"


def test_the_error_rows_vanish_at_the_configurations_own_pose():
    robot = uniform_robot(4)
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = _random_config(robot, rng)
        assert htm_model.pose_error(robot, x, _target_of(robot, x)) == pytest.approx([0.0] * 6, abs=1e-12)


def test_the_rows_are_half_the_position_error_and_half_l_times_the_sine_of_the_rotation():
    robot = uniform_robot(3)
    x = np.array([0.4, 0.3, -0.2, 1.1, 0.7, -2.0])
    t = kin.forward_transforms(robot, x)[-1]
    angle, offset = 0.2, np.array([1.0, -2.0, 0.5])
    # the target turned about Z by -angle and moved by -offset: the tip is turned by +angle from it
    target = htm_model.flatten((_rz(-angle) @ t[:3, :3]).tolist(), (t[:3, 3] - offset).tolist())
    rows = htm_model.pose_error(robot, x, target)
    length = robot.total_length_mm
    assert rows[0:3] == pytest.approx([0.0, 0.0, 0.5 * length * math.sin(angle)], abs=1e-12)
    assert rows[3:6] == pytest.approx(0.5 * offset, abs=1e-12)


def test_the_jacobian_is_the_derivative_of_the_error_rows():
    robot = uniform_robot(3)
    f = htm_model.htm_function(robot)
    rng = np.random.default_rng(5)
    x = _random_config(robot, rng)
    target = _target_of(robot, _random_config(robot, rng))
    jac = np.array(f(x, target)[2])
    step = 1e-6
    for j in range(x.size):
        dx = np.zeros(x.size)
        dx[j] = step
        plus = np.array(htm_model.pose_error(robot, x + dx, target))
        minus = np.array(htm_model.pose_error(robot, x - dx, target))
        assert jac[:, j] == pytest.approx((plus - minus) / (2 * step), abs=1e-6)
