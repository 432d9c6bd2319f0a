"""Behaviour of the paper's target paths (pdqik.common.target_paths)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pdqik.common import target_paths as paths
from pdqik.common.target_paths import PathError

L = 165.0  # the paper's 3 x 55 mm robot
STEP = 0.01


@pytest.fixture(scope="module")
def every_path() -> dict[str, paths.TargetPath]:
    return {name: paths.make_path(name, L, STEP) for name in paths.ALL_PATH_NAMES}


def spacing(path: paths.TargetPath) -> np.ndarray:
    return np.linalg.norm(np.diff(path.positions_mm, axis=0), axis=1)


def rotate_z_axis(quat: np.ndarray) -> np.ndarray:
    """Third column of the rotation matrix of each (w, x, y, z) quaternion."""
    w, x, y, z = quat.T
    return np.column_stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


def test_every_path_is_uniformly_spaced_within_one_percent_of_step(every_path):
    for name, path in every_path.items():
        d = spacing(path)
        assert d.max() <= STEP * 1.01 and d.min() >= STEP * 0.99, name
        assert (d.max() - d.min()) <= 0.01 * STEP, name


def test_every_path_has_unit_quaternions_and_contiguous_float64_arrays(every_path):
    for name, path in every_path.items():
        assert path.name == name
        assert path.positions_mm.dtype == np.float64 and path.positions_mm.flags.c_contiguous
        assert path.orientations_wxyz.flags.c_contiguous
        np.testing.assert_allclose(np.linalg.norm(path.orientations_wxyz, axis=1), 1.0, atol=1e-12)
        assert path.description


def test_poses_stack_position_then_quaternion(every_path):
    path = every_path["circle"]
    poses = path.poses()
    assert poses.shape == (len(path), 7)
    np.testing.assert_array_equal(poses[:, :3], path.positions_mm)
    np.testing.assert_array_equal(poses[:, 3:], path.orientations_wxyz)


def test_primitive_paths_lie_at_ninety_percent_height_with_tip_along_z0(every_path):
    for name in paths.PRIMITIVE_PATH_NAMES:
        path = every_path[name]
        np.testing.assert_allclose(path.positions_mm[:, 2], 0.9 * L, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(path.orientations_wxyz, np.tile([1.0, 0.0, 0.0, 0.0], (len(path), 1)))


def test_closed_paths_end_where_they_started(every_path):
    for name in ("circle", "square", "dual_loop"):
        pos = every_path[name].positions_mm
        np.testing.assert_array_equal(pos[-1], pos[0])


def test_circle_radius_is_twelve_percent_of_length_starting_on_plus_x(every_path):
    pos = every_path["circle"].positions_mm
    np.testing.assert_allclose(np.hypot(pos[:, 0], pos[:, 1]), 0.12 * L, rtol=1e-12)
    np.testing.assert_allclose(pos[0], [0.12 * L, 0.0, 0.9 * L], atol=1e-12)
    assert pos[1, 1] > 0  # counter-clockwise
    assert len(every_path["circle"]) == round(2 * math.pi * 0.12 * L / STEP) + 1


def test_square_has_four_sixty_mm_sides_and_corners_as_samples(every_path):
    xy = every_path["square"].positions_mm[:, :2]
    corners = np.array([[30, 30], [-30, 30], [-30, -30], [30, -30]], dtype=float)
    for corner in corners:
        assert np.min(np.linalg.norm(xy - corner, axis=1)) < 1e-9
    sides = np.linalg.norm(np.diff(np.vstack([corners, corners[:1]]), axis=0), axis=1)
    np.testing.assert_allclose(sides, 60.0)
    # Every point lies on the square's boundary: max(|x|, |y|) = 30.
    np.testing.assert_allclose(np.max(np.abs(xy), axis=1), 30.0, atol=1e-9)
    np.testing.assert_allclose(xy[0], [30.0, 0.0])  # +X edge midpoint start
    assert spacing(every_path["square"]).sum() == pytest.approx(240.0, rel=1e-12)


def test_square_side_is_a_parameter():
    xy = paths.square(L, 0.1, side_mm=20.0).positions_mm[:, :2]
    np.testing.assert_allclose(np.max(np.abs(xy), axis=1), 10.0, atol=1e-9)


def test_spiral_has_five_coils_from_origin_with_pitch_five_percent_of_length(every_path):
    pos = every_path["spiral"].positions_mm
    np.testing.assert_allclose(pos[0], [0.0, 0.0, 0.9 * L], atol=1e-12)
    angle = np.unwrap(np.arctan2(pos[1:, 1], pos[1:, 0]))
    # The spiral leaves the origin along +x (angle 0), so the unwrapped end
    # angle counts the coils directly.
    assert 0.0 < angle[0] < 0.01
    assert angle[-1] / (2 * math.pi) == pytest.approx(5.0, abs=1e-9)
    # Crossings of the +x axis (y goes from < 0 to >= 0 at x > 0), interpolated.
    y0, y1 = pos[:-1, 1], pos[1:, 1]
    idx = np.nonzero((y0 < 0) & (y1 >= 0) & (pos[:-1, 0] > 0))[0]
    frac = -y0[idx] / (y1[idx] - y0[idx])
    x_cross = pos[idx, 0] + frac * (pos[idx + 1, 0] - pos[idx, 0])
    np.testing.assert_allclose(np.diff(x_cross), 0.05 * L, rtol=1e-6)
    np.testing.assert_allclose(np.hypot(*pos[-1, :2]), 5 * 0.05 * L, rtol=1e-12)


def test_dual_loop_spans_sixty_by_thirty_mm_and_crosses_on_z_axis(every_path):
    pos = every_path["dual_loop"].positions_mm
    assert np.ptp(pos[:, 0]) == pytest.approx(60.0, abs=1e-5)
    assert np.ptp(pos[:, 1]) == pytest.approx(30.0, abs=1e-5)
    np.testing.assert_allclose(pos[:, :2].mean(axis=0), 0.0, atol=1e-3)  # centred
    np.testing.assert_allclose(pos[0], [0.0, 0.0, 0.9 * L], atol=1e-12)
    # Figure-eight: the path returns through the crossing half-way round.
    middle = pos[len(pos) // 2 - 5 : len(pos) // 2 + 5, :2]
    assert np.min(np.linalg.norm(middle, axis=1)) < STEP


def test_complex_path_descends_from_straight_tip_into_square_at_ninety_percent(every_path):
    path = every_path["complex"]
    pos = path.positions_mm
    np.testing.assert_allclose(pos[0], [0.0, 0.0, L], atol=1e-12)
    np.testing.assert_array_equal(path.orientations_wxyz[0], [1.0, 0.0, 0.0, 0.0])
    assert pos[-1, 2] == pytest.approx(0.9 * L, abs=1e-12)
    assert np.all(np.diff(pos[:, 2]) <= 1e-12)  # never climbs
    half = paths.COMPLEX_SIDE_FRACTION * L / 2
    lower = pos[np.isclose(pos[:, 2], 0.9 * L, rtol=0.0, atol=1e-9)]
    np.testing.assert_allclose(np.max(np.abs(lower[:, :2]), axis=1), half, atol=1e-9)
    np.testing.assert_allclose(pos[-1], [half, 0.0, 0.9 * L], atol=1e-9)


def test_complex_path_tip_z_axis_points_at_the_aim_point(every_path):
    path = every_path["complex"]
    towards = np.array([0.0, 0.0, L]) - path.positions_mm[1:]
    towards /= np.linalg.norm(towards, axis=1, keepdims=True)
    np.testing.assert_allclose(rotate_z_axis(path.orientations_wxyz[1:]), towards, atol=1e-12)


def test_complex_path_orientation_has_no_twist(every_path):
    # Swing-only rotations from Z0 have a zero z quaternion component.
    np.testing.assert_array_equal(every_path["complex"].orientations_wxyz[:, 3], 0.0)


def test_complex_path_can_point_away_from_another_aim_point():
    path = paths.complex_path(L, 0.1, aim_point_mm=(0.0, 0.0, 0.0), point_away_from_aim=True)
    radial = path.positions_mm / np.linalg.norm(path.positions_mm, axis=1, keepdims=True)
    np.testing.assert_allclose(rotate_z_axis(path.orientations_wxyz), radial, atol=1e-12)


def test_aim_quaternions_use_half_turn_when_direction_is_minus_z():
    quat = paths.aim_quaternions(np.array([[0.0, 0.0, 5.0]]), np.zeros(3))
    np.testing.assert_allclose(rotate_z_axis(quat), [[0.0, 0.0, -1.0]], atol=1e-15)


def test_paths_scale_with_robot_length():
    pos = paths.circle(330.0, 0.05).positions_mm
    np.testing.assert_allclose(np.hypot(pos[:, 0], pos[:, 1]), 0.12 * 330.0, rtol=1e-12)
    np.testing.assert_allclose(pos[:, 2], 0.9 * 330.0)


def test_the_fine_circle_has_one_pose_per_step_of_its_circumference():
    path = paths.circle(L, STEP)
    assert 12_000 < len(path) < 13_000


def test_path_arrays_are_read_only(every_path):
    with pytest.raises(ValueError):
        every_path["circle"].positions_mm[0, 0] = 1.0


@pytest.mark.parametrize("name", ["ellipse", "", None])
def test_unknown_path_name_is_named_in_error(name):
    with pytest.raises(PathError, match=r"unknown path name .*choose one of circle"):
        paths.make_path(name, L)  # type: ignore[arg-type]


@pytest.mark.parametrize("step", [0.0, -0.01, math.nan, math.inf, "fine"])
def test_bad_step_is_named_in_error(step):
    with pytest.raises(PathError, match=r"step_mm must be a finite number > 0; got"):
        paths.make_path("circle", L, step)


@pytest.mark.parametrize("length", [0.0, -165.0, math.nan, True])
def test_bad_length_is_named_in_error(length):
    with pytest.raises(PathError, match=r"total_length_mm must be a finite number > 0"):
        paths.square(length)


def test_too_fine_step_is_refused_with_suggested_step():
    with pytest.raises(PathError, match=r"the limit is .*Use a step of at least"):
        paths.spiral(L, 1e-6)


def test_bad_shape_parameters_are_named_in_error():
    with pytest.raises(PathError, match="side_mm"):
        paths.square(L, side_mm=-1.0)
    with pytest.raises(PathError, match="width_mm"):
        paths.dual_loop(L, width_mm=0.0)
    with pytest.raises(PathError, match="coils must be an integer >= 1"):
        paths.spiral(L, coils=2.5)  # type: ignore[arg-type]
    with pytest.raises(PathError, match="aim_point_mm"):
        paths.complex_path(L, aim_point_mm=(0.0, 1.0))  # type: ignore[arg-type]
