"""PCC forward kinematics: closed forms, transform vs dual quaternion, theta = 0, backbones."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pdqik.server.core import kinematics as kin
from pdqik.server.core.dual_quaternion import quat_to_matrix
from pdqik.server.core.errors import InvalidConfigurationError
from pdqik.server.core.robot import uniform_robot


def _rz(a):
    return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])


def _ry(a):
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])


def test_straight_robot_tip_is_on_the_z_axis_at_full_length(paper_robot):
    pos, quat = kin.tip_pose(paper_robot, np.zeros(6))
    assert pos == pytest.approx([0.0, 0.0, 165.0], abs=1e-12)
    assert quat == pytest.approx([1.0, 0.0, 0.0, 0.0], abs=1e-15)


def test_one_planar_arc_matches_eq1():
    robot = uniform_robot(1, length_mm=50.0)
    theta, phi = 0.7, 0.0
    pos, _ = kin.tip_pose(robot, [theta, phi])
    expected = (50.0 / theta) * np.array([1 - math.cos(theta), 0.0, math.sin(theta)])
    assert pos == pytest.approx(expected, abs=1e-12)


def test_quarter_circle_ends_at_radius_offset_and_turned_90_deg_about_y():
    robot = uniform_robot(1, length_mm=100.0)
    radius = 100.0 / (math.pi / 2)
    pos, quat = kin.tip_pose(robot, [math.pi / 2, 0.0])
    assert pos == pytest.approx([radius, 0.0, radius], abs=1e-12)
    assert quat_to_matrix(quat) == pytest.approx(_ry(math.pi / 2), abs=1e-15)


def test_bending_plane_angle_rotates_the_arc_about_z():
    robot = uniform_robot(1, length_mm=60.0)
    base, _ = kin.tip_pose(robot, [0.9, 0.0])
    turned, _ = kin.tip_pose(robot, [0.9, 1.1])
    assert turned == pytest.approx(_rz(1.1) @ base, abs=1e-12)


def test_section_rotation_is_rz_phi_ry_theta_rz_minus_phi():
    rng = np.random.default_rng(7)
    for theta, phi in rng.uniform(-3, 3, size=(20, 2)):
        t = kin.section_transform(theta, phi, 55.0)
        assert t[:3, :3] == pytest.approx(_rz(phi) @ _ry(theta) @ _rz(-phi), abs=1e-15)


@pytest.mark.parametrize("n", [1, 2, 3, 6, 12])
def test_dual_quaternion_and_transform_chains_agree_to_1e_12(n):
    robot = uniform_robot(n)
    rng = np.random.default_rng(100 + n)
    for _ in range(50):
        x = rng.uniform(-math.radians(100), math.radians(100), 2 * n)
        x[1::2] = rng.uniform(-math.pi, math.pi, n)
        t = kin.forward_transforms(robot, x)[-1]
        pos, quat = kin.tip_pose(robot, x)
        assert np.max(np.abs(t[:3, 3] - pos)) < 1e-12
        assert np.max(np.abs(t[:3, :3] - quat_to_matrix(quat))) < 1e-12


@pytest.mark.parametrize("n", [1, 3, 12])
def test_the_entrywise_transform_chain_equals_the_matrix_product(n):
    robot = uniform_robot(n)
    rng = np.random.default_rng(200 + n)
    for _ in range(20):
        x = rng.uniform(-math.radians(100), math.radians(100), 2 * n)
        t = kin.forward_transforms(robot, x)[-1]
        rot, pos = kin.chain_transform(list(x), robot.lengths_mm())
        assert np.array(rot) == pytest.approx(t[:3, :3], abs=1e-14)
        assert np.array(pos) == pytest.approx(t[:3, 3], abs=1e-12)


def test_closed_form_section_equals_the_product_of_eq4_to_eq7():
    rng = np.random.default_rng(8)
    for theta, phi in rng.uniform(-3, 3, size=(50, 2)):
        literal = kin.section_dq(theta, phi, 55.0)
        closed = kin.section_dq_closed(theta, phi, 55.0)
        assert closed == pytest.approx(literal, abs=1e-14)


def test_sinc_is_one_at_zero_and_continuous_across_the_series_bound():
    assert kin.sinc(0.0) == 1.0
    b = kin.SINC_SERIES_BOUND
    for x in (b * (1 - 1e-9), b, b * (1 + 1e-9), 1e-8, -1e-5, 5e-3):
        assert kin.sinc(x) == pytest.approx(math.sin(x) / x, rel=2e-16, abs=0)


def test_straight_and_nearly_straight_sections_never_divide_by_zero():
    robot = uniform_robot(2)
    for theta in (0.0, 1e-300, -1e-12, 1e-9):
        pos, quat = kin.tip_pose(robot, [theta, 0.3, theta, -0.2])
        assert np.all(np.isfinite(pos)) and np.all(np.isfinite(quat))
        assert pos == pytest.approx([0.0, 0.0, 110.0], abs=1e-6)


def test_symbolic_sinc_derivative_is_finite_at_zero():
    import casadi as ca

    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [kin.sinc_symbolic(x), ca.jacobian(kin.sinc_symbolic(x), x)])
    value, slope = (float(v) for v in f(0.0))
    assert value == 1.0 and slope == 0.0


def test_backbone_starts_at_the_base_ends_at_the_tip_and_sections_join(paper_robot):
    x = [0.5, 0.2, -0.3, 1.0, 0.8, -2.0]
    pts = kin.backbone_points(paper_robot, x, samples_per_section=30)
    assert pts.shape == (3, 31, 3)
    assert pts[0, 0] == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
    assert pts[-1, -1] == pytest.approx(kin.tip_pose(paper_robot, x)[0], abs=1e-12)
    for i in range(2):
        assert pts[i, -1] == pytest.approx(pts[i + 1, 0], abs=1e-12)


def test_backbone_polyline_is_as_long_as_the_arcs(paper_robot):
    pts = kin.backbone_points(paper_robot, [1.2, 0.0, 0.4, 2.0, 0.9, 1.0], samples_per_section=400)
    lengths = np.linalg.norm(np.diff(pts, axis=1), axis=2).sum(axis=1)
    assert lengths == pytest.approx([55.0, 55.0, 55.0], rel=1e-5)


def test_configuration_of_the_wrong_length_is_a_named_error(paper_robot):
    with pytest.raises(InvalidConfigurationError, match=r"has 4 values, robot 'paper3' needs 6"):
        kin.tip_pose(paper_robot, [0.0] * 4)


def test_non_finite_configuration_is_a_named_error(paper_robot):
    with pytest.raises(InvalidConfigurationError, match=r"non-finite"):
        kin.forward_transforms(paper_robot, [0.0, math.nan, 0, 0, 0, 0])


def test_backbone_needs_at_least_one_sample(paper_robot):
    with pytest.raises(InvalidConfigurationError, match=r"samples_per_section = 0"):
        kin.backbone_points(paper_robot, [0.0] * 6, samples_per_section=0)
