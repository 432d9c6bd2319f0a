"""The Fig. 3 feasible-solution map and workspace reach (pdqik.bench.paper.density)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pdqik.bench.paper import density as sd
from pdqik.bench.paper.density import DensityError, DensityOptions
from pdqik.server.core import kinematics
from pdqik.server.core.robot import uniform_robot


@pytest.fixture(scope="module")
def robot3():
    return uniform_robot(3)


def test_vectorised_tip_positions_match_the_kinematics_module():
    for n in (1, 3, 5):
        robot = uniform_robot(n)
        configs = np.random.default_rng(n).uniform(-1.7, 1.7, (40, 2 * n))
        configs[0] = 0.0  # straight: sinc branch at theta = 0
        expected = np.array([kinematics.tip_pose(robot, c)[0] for c in configs])
        np.testing.assert_allclose(sd.tip_positions_mm(robot, configs), expected, atol=1e-9)


def test_same_solution_is_counted_once_whatever_its_sign_convention():
    a = sd._bending_vectors(np.array([0.5, 0.2, 0.3, -1.0]))
    b = sd._bending_vectors(np.array([-0.5, 0.2 + math.pi, 0.3, -1.0]))  # (theta, phi) ~ (-theta, phi + pi)
    c = sd._bending_vectors(np.array([0.5, 0.2, 0.31, -1.0]))
    assert sd._count_distinct([a, b, c], 1e-3) == 2


def planar_s_shape_reach_mm(length_mm: float) -> float:
    """Radius of the symmetric S (theta, 0, -theta) of 3 sections whose tip is at 0.9 L, mm.

    Its tip is at x = l (2 (1 - cos a) / a + sin a), z = l (2 sin a / a + cos a); z falls with a,
    so a bisection on z = 2.7 l finds the bend at 0.9 L.
    """
    low, high = 1e-6, math.pi / 2
    for _ in range(200):
        mid = 0.5 * (low + high)
        if 2 * math.sin(mid) / mid + math.cos(mid) > 2.7:
            low = mid
        else:
            high = mid
    return length_mm * (2 * (1 - math.cos(low)) / low + math.sin(low))


def test_reach_with_tip_along_z0_is_the_s_shape_radius(robot3):
    # A brute-force search over planar (theta1, theta2, -theta1-theta2) finds the same maximum.
    expected = planar_s_shape_reach_mm(55.0)
    reach = sd.reach_radius_mm(robot3, DensityOptions(starts=32))
    assert expected - 0.1 < reach <= expected + 0.05


def test_small_map_counts_solutions_inside_the_reach_and_none_outside(robot3):
    opts = DensityOptions(grid_points=7, starts=4, samples=20_000, directions=8)
    units = []
    density = sd.feasible_solution_density(robot3, opts, progress=units.append)
    assert sum(units) == sd.work_units(opts) == 49 * (4 + 8)
    xx, yy = np.meshgrid(density.x_mm, density.y_mm)
    radius = np.hypot(xx, yy)
    assert density.counts.shape == (7, 7) and density.counts.max() <= 4
    assert np.all(density.counts[radius > density.pose_reach_mm] == 0)
    assert np.all(density.counts[radius < 0.8 * density.pose_reach_mm] >= 1)
    assert 0 < density.configurations.sum() <= opts.samples
    assert density.pose_reach_mm <= density.position_reach_mm  # fixing the orientation can only shrink it
    # Feasible orientations: all or nearly all at the centre, none beyond the free reach, and
    # (unlike the distinct count, 2 almost everywhere) fewer towards the boundary.
    assert density.orientations.max() <= 8 and density.orientations[3, 3] >= 7
    assert np.all(density.orientations[radius > density.position_reach_mm + 5.0] == 0)
    ring = (radius > 0.6 * density.pose_reach_mm) & (radius <= density.position_reach_mm)
    assert density.orientations[ring].mean() < density.orientations[3, 3]


@pytest.mark.parametrize(
    "field, value",
    [
        ("grid_points", 2),
        ("starts", 0),
        ("extent_fraction", 0.0),
        ("samples", 0),
        ("band_fraction", 0.9),
        ("directions", 0),
        ("direction_tries", 0),
        ("cone_deg", 200.0),
    ],
)
def test_density_options_reject_values_outside_their_range(field, value):
    with pytest.raises(DensityError, match=f"{field} = {value!r}"):
        DensityOptions(**{field: value})
