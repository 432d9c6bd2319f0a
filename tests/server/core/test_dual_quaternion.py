"""Dual quaternion helpers: products, inverses, poses, normalisation, the q == -q ambiguity."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pdqik.server.core import dual_quaternion as dq
from pdqik.server.core.errors import InvalidPoseError


def _random_pose(rng):
    q = rng.normal(size=4)
    return rng.uniform(-100, 100, 3), q / np.linalg.norm(q)


def test_pose_round_trips_through_a_dual_quaternion():
    rng = np.random.default_rng(1)
    for _ in range(100):
        pos, quat = _random_pose(rng)
        p2, q2 = dq.dq_to_pose(dq.dq_from_pose(pos, quat))
        assert p2 == pytest.approx(pos, abs=1e-12)
        assert q2 == pytest.approx(quat, abs=1e-15)


def test_product_composes_transforms_like_matrices():
    rng = np.random.default_rng(2)
    for _ in range(50):
        (pa, qa), (pb, qb) = _random_pose(rng), _random_pose(rng)
        ta, tb = np.eye(4), np.eye(4)
        ta[:3, :3], ta[:3, 3] = dq.quat_to_matrix(qa), pa
        tb[:3, :3], tb[:3, 3] = dq.quat_to_matrix(qb), pb
        pos, quat = dq.dq_to_pose(dq.dq_mul(dq.dq_from_pose(pa, qa), dq.dq_from_pose(pb, qb)))
        t = ta @ tb
        assert pos == pytest.approx(t[:3, 3], abs=1e-11)
        assert dq.quat_to_matrix(quat) == pytest.approx(t[:3, :3], abs=1e-14)


def test_conjugate_is_the_inverse_and_division_by_itself_is_identity():
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = dq.dq_from_pose(*_random_pose(rng))
        assert dq.dq_mul(q, dq.dq_conj(q)) == pytest.approx(dq.IDENTITY_DQ, abs=1e-12)
        assert dq.dq_divide(q, q) == pytest.approx(dq.IDENTITY_DQ, abs=1e-12)


def test_division_of_eq15_gives_the_relative_transform():
    rng = np.random.default_rng(4)
    a, b = dq.dq_from_pose(*_random_pose(rng)), dq.dq_from_pose(*_random_pose(rng))
    assert dq.dq_mul(dq.dq_divide(a, b), b) == pytest.approx(a, abs=1e-11)


def test_q_and_minus_q_are_the_same_transform():
    q = dq.dq_from_pose([1.0, 2.0, 3.0], [0.5, 0.5, 0.5, 0.5])
    assert dq.same_transform(q, -q)
    p1, r1 = dq.dq_to_pose(q)
    p2, r2 = dq.dq_to_pose(-q)
    assert p1 == pytest.approx(p2, abs=1e-14)
    assert dq.quat_to_matrix(r1) == pytest.approx(dq.quat_to_matrix(r2), abs=1e-15)


def test_align_sign_picks_the_cover_closest_to_the_reference():
    q = dq.dq_from_pose([0.0, 0.0, 1.0], [0.1, 0.0, 0.0, math.sqrt(1 - 0.01)])
    assert dq.align_sign(-q, q) == pytest.approx(q)
    assert dq.align_sign(q, q) == pytest.approx(q)


def test_normalize_restores_unit_norm_and_the_dual_part_constraint():
    rng = np.random.default_rng(5)
    q = dq.dq_from_pose(*_random_pose(rng)) * 1.3 + rng.normal(scale=1e-3, size=8)
    n = dq.dq_normalize(q)
    assert np.linalg.norm(n[:4]) == pytest.approx(1.0, abs=1e-15)
    assert float(np.dot(n[:4], n[4:])) == pytest.approx(0.0, abs=1e-12)


def test_normalize_rejects_a_zero_real_part():
    with pytest.raises(InvalidPoseError, match=r"real part has norm 0\.0"):
        dq.dq_normalize(np.zeros(8))


def test_matrix_quaternion_round_trip_for_every_branch():
    rng = np.random.default_rng(6)
    cases = [np.array([0.0, 1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0, 0.0]), np.array([0.0, 0.0, 0.0, 1.0])]
    cases += [q / np.linalg.norm(q) for q in rng.normal(size=(50, 4))]
    for q in cases:
        back = dq.matrix_to_quat(dq.quat_to_matrix(q))
        assert dq.same_transform(np.r_[back, np.zeros(4)], np.r_[q, np.zeros(4)], tol=1e-12)


def test_rotation_angle_is_sign_invariant():
    q = np.array([math.cos(0.3), math.sin(0.3), 0.0, 0.0])
    assert dq.rotation_angle_rad(q, [1, 0, 0, 0]) == pytest.approx(0.6)
    assert dq.rotation_angle_rad(-q, [1, 0, 0, 0]) == pytest.approx(0.6)


@pytest.mark.parametrize(
    "value,match",
    [
        ([1.0, 0.0, 0.0], r"4 components"),
        ([math.nan, 0.0, 0.0, 1.0], r"non-finite"),
        ([2.0, 0.0, 0.0, 0.0], r"norm 2 is outside 1 \+/- 0\.001"),
    ],
)
def test_malformed_quaternions_are_named_errors(value, match):
    with pytest.raises(InvalidPoseError, match=match):
        dq.validated_unit_quaternion(value)


def test_a_nearly_unit_quaternion_is_normalised():
    q = dq.validated_unit_quaternion([1.0005, 0.0, 0.0, 0.0])
    assert q == pytest.approx([1.0, 0.0, 0.0, 0.0], abs=1e-15)
