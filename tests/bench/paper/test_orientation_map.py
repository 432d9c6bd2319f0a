"""Feasible tip orientations per point, Fig. 3's left panel (pdqik.bench.paper.orientation_map)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pdqik.bench.paper import orientation_map as om
from pdqik.server.core.robot import uniform_robot
from pdqik.server.core.solver import IkSolver


def rotate_z(quat: np.ndarray) -> np.ndarray:
    """The image of +Z under each (w, x, y, z) quaternion."""
    w, x, y, z = quat.T
    return np.column_stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


@pytest.mark.parametrize("count, cone", [(1, 60.0), (32, 60.0), (200, 30.0), (50, 180.0)])
def test_cap_directions_are_unit_vectors_within_the_cone_and_spread_over_it(count, cone):
    d = om.cap_directions(count, cone)
    assert d.shape == (count, 3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    assert np.all(d[:, 2] >= math.cos(math.radians(cone)) - 1e-12)
    if count >= 50:  # equal-area bands: as many directions in the cap's outer half of area as in its inner
        mid = 0.5 * (1 + math.cos(math.radians(cone)))
        assert abs(int((d[:, 2] > mid).sum()) - count // 2) <= 1


def test_direction_quaternions_turn_z0_onto_each_direction():
    d = om.cap_directions(40, 75.0)
    np.testing.assert_allclose(rotate_z(om.direction_quaternions(d)), d, atol=1e-12)


class CountingSolver:
    """Stands in for IkSolver: converges at x <= limit_mm, counts the targets it is given."""

    def __init__(self, limit_mm: float) -> None:
        self.limit_mm, self.calls = limit_mm, 0

    def reset(self, start=None) -> None:
        pass

    def solve_raw(self, target) -> int:
        self.calls += 1
        return 0 if target[0] <= self.limit_mm else 3


def test_points_beyond_the_robot_length_count_zero_without_a_solve():
    solver = CountingSolver(limit_mm=math.inf)
    axis = np.array([-100.0, 0.0, 100.0])
    counts = om.feasible_orientations(
        solver,
        axis,
        z_mm=148.5,
        length_mm=165.0,
        quaternions=om.direction_quaternions(om.cap_directions(4, 60.0)),
        random_starts=lambda: np.zeros((2, 6)),
    )
    assert counts[1, 1] == 4 and counts[0, 0] == 0  # (0, 0) reached; a corner beyond L
    reachable = sum(math.hypot(x, y, 148.5) <= 165.0 for y in axis for x in axis)
    assert solver.calls == 4 * reachable  # the first guess converges: no random start is tried


def test_a_direction_counts_when_any_start_converges_and_not_otherwise():
    solver = CountingSolver(limit_mm=-50.0)
    counts = om.feasible_orientations(
        solver,
        np.array([-60.0, 0.0]),
        z_mm=0.0,
        length_mm=165.0,
        quaternions=om.direction_quaternions(om.cap_directions(2, 60.0)),
        random_starts=lambda: np.zeros((3, 6)),
    )
    assert counts[:, 0].tolist() == [2, 2] and counts[:, 1].tolist() == [0, 0]
    assert solver.calls == 2 * 2 * 1 + 2 * 2 * 4  # feasible: one try each; infeasible: all four


def test_the_real_robot_reaches_fewer_orientations_near_its_workspace_boundary():
    robot = uniform_robot(3)
    solver = IkSolver(robot, om.solver_options())
    rng = np.random.default_rng(0)

    counts = om.feasible_orientations(
        solver,
        np.array([0.0, 60.0]),
        z_mm=0.9 * robot.total_length_mm,
        length_mm=robot.total_length_mm,
        quaternions=om.direction_quaternions(om.cap_directions(16, 60.0)),
        random_starts=lambda: rng.uniform(-1.5, 1.5, (3, 6)),
    )
    assert counts[0, 0] >= 12 and counts[0, 1] < counts[0, 0] // 2  # centre against r = 60 mm
