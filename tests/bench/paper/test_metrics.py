"""Behaviour of the paper's evaluation metrics (pdqik.bench.paper.metrics)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pdqik.bench.paper import metrics
from pdqik.bench.paper.metrics import MetricsError

IDENTITY = np.array([[1.0, 0.0, 0.0, 0.0]])


def axis_angle(axis, angle: float) -> np.ndarray:
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, av, bw, bv = a[0], a[1:], b[0], b[1:]
    return np.concatenate([[aw * bw - av @ bv], aw * bv + bw * av + np.cross(av, bv)])


# ------------------------------------------------------------------ tip error
def test_tip_error_is_euclidean_distance_per_step():
    achieved = np.array([[3.0, 4.0, 0.0], [1.0, 1.0, 1.0]])
    desired = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    np.testing.assert_allclose(metrics.tip_error_mm(achieved, desired), [5.0, 0.0])


def test_tip_error_rejects_mismatched_and_empty_input():
    with pytest.raises(MetricsError, match=r"achieved_mm has shape \(2, 3\) but desired_mm"):
        metrics.tip_error_mm(np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(MetricsError, match=r"desired_mm must have shape \(P, 3\)"):
        metrics.tip_error_mm(np.zeros((1, 3)), np.zeros((1, 2)))
    with pytest.raises(MetricsError, match="NaN"):
        metrics.tip_error_mm(np.full((1, 3), np.nan), np.zeros((1, 3)))


# ------------------------------------------------------------------ orientation
@pytest.mark.parametrize("axis, column", [((1, 0, 0), 2), ((0, 1, 0), 0), ((0, 0, 1), 1)])
def test_small_rotation_about_one_axis_shows_only_in_its_angle(axis, column):
    # Columns are (pitch about Y, yaw about Z, roll about X).
    err = metrics.orientation_error_rad(axis_angle(axis, 0.1)[None], IDENTITY)
    expected = np.zeros(3)
    expected[column] = 0.1
    np.testing.assert_allclose(err[0], expected, atol=1e-15)


def test_roll_of_point_one_rad_gives_roll_only():
    err = metrics.orientation_error_rad(axis_angle((1, 0, 0), -0.1)[None], IDENTITY)
    assert err[0, 2] == pytest.approx(0.1, abs=1e-15)  # absolute value
    assert err[0, 0] == 0.0 and err[0, 1] == 0.0


def test_orientation_error_is_invariant_to_quaternion_sign():
    rng = np.random.default_rng(42)
    act = rng.normal(size=(50, 4))
    des = rng.normal(size=(50, 4))
    base = metrics.orientation_error_rad(act, des)
    np.testing.assert_allclose(metrics.orientation_error_rad(-act, des), base, atol=1e-14)
    np.testing.assert_allclose(metrics.orientation_error_rad(act, -des), base, atol=1e-14)


def test_orientation_error_is_the_relative_rotation_not_an_angle_difference():
    # The same 0.05 rad roll error on top of a far-off desired pose: the
    # metric sees only the 0.05 rad, whatever the desired pose is.
    rng = np.random.default_rng(3)
    for _ in range(10):
        desired = axis_angle(rng.normal(size=3), rng.uniform(0, math.pi))
        achieved = quat_mul(desired, axis_angle((1, 0, 0), 0.05))
        err = metrics.orientation_error_rad(achieved[None], desired[None])
        np.testing.assert_allclose(err[0], [0.0, 0.0, 0.05], atol=1e-12)


def test_orientation_error_follows_zyx_euler_order():
    yaw, pitch, roll = 0.3, -0.2, 0.1
    q = quat_mul(
        quat_mul(axis_angle((0, 0, 1), yaw), axis_angle((0, 1, 0), pitch)), axis_angle((1, 0, 0), roll)
    )
    err = metrics.orientation_error_rad(q[None], IDENTITY)
    np.testing.assert_allclose(err[0], [0.2, 0.3, 0.1], atol=1e-14)


def test_orientation_error_normalises_and_keeps_tiny_errors():
    err = metrics.orientation_error_rad(3.0 * axis_angle((0, 1, 0), 1e-9)[None], IDENTITY)
    assert err[0, 0] == pytest.approx(1e-9, rel=1e-6)


def test_orientation_error_rejects_zero_quaternion_and_bad_shape():
    with pytest.raises(MetricsError, match="zero quaternion at row 1"):
        metrics.orientation_error_rad(np.vstack([IDENTITY, np.zeros((1, 4))]), np.tile(IDENTITY, (2, 1)))
    with pytest.raises(MetricsError, match=r"achieved_wxyz must have shape \(P, 4\)"):
        metrics.orientation_error_rad(np.zeros((2, 3)), IDENTITY)


# ------------------------------------------------------------------ SBS
def test_sbs_matches_hand_computation_with_phi_wrapping():
    # n = 2 sections, P = 2 steps, no initial configuration -> 1 difference row.
    # dtheta = (0.3 - 0.1, 0.1 - 0.2) = (0.2, -0.1)              -> |.| sum 0.3
    # dphi   = (-3.1 - 3.1, 3.0 + 3.1) = (-6.2, 6.1), wrapped to
    #          (2 pi - 6.2, 6.1 - 2 pi) = (0.0832, -0.1832)      -> |.| sum 4 pi - 12.3
    # SBS = (0.3 + 4 pi - 12.3) / (n * (P - 1)) = (4 pi - 12) / 2 = 2 pi - 6
    theta = np.array([[0.1, 0.2], [0.3, 0.1]])
    phi = np.array([[3.1, -3.1], [-3.1, 3.0]])
    sbs = metrics.sequential_backbone_smoothness(theta, phi)
    assert sbs == pytest.approx(2 * math.pi - 6.0, abs=1e-12)


def test_sbs_with_initial_configuration_averages_over_all_p_steps():
    # Start (0, 0) for one section, steps theta 0.1, 0.3 and phi 0.2, 0.2:
    # |0.1| + |0.2| + |0.2| + |0| = 0.5 over n P = 1 * 2 -> 0.25.
    theta = np.array([[0.1], [0.3]])
    phi = np.array([[0.2], [0.2]])
    sbs = metrics.sequential_backbone_smoothness(theta, phi, np.zeros(1), np.zeros(1))
    assert sbs == pytest.approx(0.25, abs=1e-15)
    # Without the start only the single step 0.1 -> 0.3 counts: 0.2 / 1.
    assert metrics.sequential_backbone_smoothness(theta, phi) == pytest.approx(0.2)


def test_sbs_of_constant_configuration_is_zero_and_of_random_walk_is_mean_step():
    rng = np.random.default_rng(11)
    still = np.tile(rng.uniform(0, 1, size=(1, 3)), (20, 1))
    assert metrics.sequential_backbone_smoothness(still, still) == 0.0
    steps = rng.uniform(-0.01, 0.01, size=(100, 3))
    walk = np.cumsum(steps, axis=0)
    expected = 2 * np.abs(steps[1:]).mean()  # theta and phi take the same steps
    assert metrics.sequential_backbone_smoothness(walk, walk) == pytest.approx(expected)


def test_sbs_rejects_bad_input():
    with pytest.raises(MetricsError, match="theta_rad has shape"):
        metrics.sequential_backbone_smoothness(np.zeros((3, 2)), np.zeros((3, 3)))
    with pytest.raises(MetricsError, match="both theta0_rad and phi0_rad"):
        metrics.sequential_backbone_smoothness(np.zeros((3, 2)), np.zeros((3, 2)), np.zeros(2))
    with pytest.raises(MetricsError, match="no differences"):
        metrics.sequential_backbone_smoothness(np.zeros((1, 2)), np.zeros((1, 2)))
    with pytest.raises(MetricsError, match="one per section"):
        metrics.sequential_backbone_smoothness(np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(3), np.zeros(3))
    with pytest.raises(MetricsError, match=r"theta_rad must have shape \(P, n\)"):
        metrics.sequential_backbone_smoothness(np.zeros((0, 2)), np.zeros((0, 2)))


def test_squared_sbs_sums_sections_and_averages_over_steps_with_phi_wrapped():
    # The hand case above: dtheta = (0.2, -0.1), dphi wrapped = (2 pi - 6.2, 6.1 - 2 pi).
    # One difference row, so SBS2 = 0.04 + 0.01 + (2 pi - 6.2)^2 + (6.1 - 2 pi)^2.
    theta = np.array([[0.1, 0.2], [0.3, 0.1]])
    phi = np.array([[3.1, -3.1], [-3.1, 3.0]])
    expected = 0.05 + (2 * math.pi - 6.2) ** 2 + (6.1 - 2 * math.pi) ** 2
    assert metrics.squared_backbone_smoothness(theta, phi) == pytest.approx(expected, abs=1e-12)


def test_squared_sbs_of_a_uniform_turn_is_n_times_the_squared_step():
    # Three sections whose phi turn once in P equal steps: SBS2 = 3 (2 pi / P)^2 exactly.
    steps = 400
    phi = np.tile(np.linspace(0.0, 2 * math.pi, steps + 1)[:, None], (1, 3))
    theta = np.full_like(phi, 0.7)
    assert metrics.squared_backbone_smoothness(theta, phi) == pytest.approx(3 * (2 * math.pi / steps) ** 2)
    # Eq. 14 of the same turn: 2 pi / P (the floor the paper's value sits far below).
    assert metrics.sequential_backbone_smoothness(theta, phi) == pytest.approx(2 * math.pi / steps)


def test_squared_sbs_with_initial_configuration_counts_the_first_step():
    theta, phi = np.array([[0.1], [0.3]]), np.array([[0.2], [0.2]])
    # steps from (0, 0): (0.1, 0.2) then (0.2, 0): (0.01 + 0.04 + 0.04) / 2
    got = metrics.squared_backbone_smoothness(theta, phi, np.zeros(1), np.zeros(1))
    assert got == pytest.approx(0.045, abs=1e-15)


def test_squared_sbs_rejects_bad_input_like_eq14():
    with pytest.raises(MetricsError, match="theta_rad has shape"):
        metrics.squared_backbone_smoothness(np.zeros((3, 2)), np.zeros((3, 3)))
    with pytest.raises(MetricsError, match="no differences"):
        metrics.squared_backbone_smoothness(np.zeros((1, 2)), np.zeros((1, 2)))
    with pytest.raises(MetricsError, match="NaN or inf"):
        metrics.squared_backbone_smoothness(np.full((2, 1), np.nan), np.zeros((2, 1)))


# ------------------------------------------------------------------ wrap, frequency, percentiles
def test_wrap_angle_maps_into_half_open_interval_keeping_plus_pi():
    a = np.array([0.0, math.pi, -math.pi, 3 * math.pi, 2 * math.pi + 0.1, -0.1 - 4 * math.pi])
    np.testing.assert_allclose(
        metrics.wrap_angle_rad(a), [0.0, math.pi, math.pi, math.pi, 0.1, -0.1], atol=1e-12
    )
    assert isinstance(metrics.wrap_angle_rad(7.0), float)
    rng = np.random.default_rng(5)
    wrapped = metrics.wrap_angle_rad(rng.uniform(-50, 50, size=(4, 5)))
    assert wrapped.shape == (4, 5) and np.all(wrapped > -math.pi) and np.all(wrapped <= math.pi)


def test_frequency_is_steps_per_second():
    assert metrics.frequency_hz(12_442, 10.0) == pytest.approx(1244.2)
    assert metrics.frequency_hz(np.int64(5), 0.5) == 10.0


@pytest.mark.parametrize(
    "steps, seconds, match",
    [
        (0, 1.0, "steps must be an integer >= 1"),
        (2.5, 1.0, "steps must be an integer"),
        (True, 1.0, "steps must be"),
        (10, 0.0, "seconds must be finite and > 0"),
        (10, math.inf, "seconds must be finite"),
        (10, "1", "seconds must be finite"),
    ],
)
def test_frequency_rejects_bad_input(steps, seconds, match):
    with pytest.raises(MetricsError, match=match):
        metrics.frequency_hz(steps, seconds)


def test_percentiles_are_in_microseconds():
    samples_us = np.arange(1, 1001, dtype=float)  # 1 .. 1000 us
    stats = metrics.percentiles_us(samples_us)
    assert set(stats) == {"p50", "p99", "p999", "max", "mean"}
    assert stats["p50"] == pytest.approx(500.5)
    assert stats["p99"] == pytest.approx(990.01)
    assert stats["p999"] == pytest.approx(999.001)
    assert stats["max"] == 1000.0 and stats["mean"] == pytest.approx(500.5)
    in_seconds = metrics.percentiles_us(samples_us * 1e-6, unit="s")
    for key, value in stats.items():
        assert in_seconds[key] == pytest.approx(value)


def test_percentiles_reject_empty_negative_and_unknown_unit():
    with pytest.raises(MetricsError, match="empty"):
        metrics.percentiles_us(np.array([]))
    with pytest.raises(MetricsError, match=">= 0"):
        metrics.percentiles_us(np.array([1.0, -2.0]))
    with pytest.raises(MetricsError, match="unit must be 'us' or 's'"):
        metrics.percentiles_us(np.array([1.0]), unit="ms")
