"""The precomputed cable map agrees with the tendon model of tendons.py."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pdqik.server.cable_map import CableMap
from pdqik.server.robot import load_robot, uniform_robot
from pdqik.server.tendons import cable_displacements_mm


@pytest.mark.parametrize("name", ["paper3.toml", "unequal4.toml", "uniform12.toml"])
def test_matches_tendons_py_on_random_configurations(robots_dir, name):
    robot = load_robot(robots_dir / name)
    cables = CableMap(robot)
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = np.empty(2 * robot.n_sections)
        x[0::2] = rng.uniform(-1, 1, robot.n_sections) * np.array(robot.max_bending_rad())
        x[1::2] = rng.uniform(-math.pi, math.pi, robot.n_sections)
        got = cables.displacements_mm(x.tolist())
        want = cable_displacements_mm(robot, x.tolist())
        assert [len(row) for row in got] == [len(row) for row in want]
        np.testing.assert_allclose(np.concatenate(got), np.concatenate(want), atol=1e-12)


def test_reads_only_the_first_2n_values_of_a_longer_buffer():
    robot = uniform_robot(2)
    config = [0.3, 0.5, -0.2, 1.0]
    assert CableMap(robot).displacements_mm(config + [99.0] * 20) == CableMap(robot).displacements_mm(config)


def test_straight_robot_moves_no_cable():
    robot = uniform_robot(3)
    assert all(v == 0.0 for row in CableMap(robot).displacements_mm([0.0] * 6) for v in row)
