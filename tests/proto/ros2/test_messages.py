"""REP 103 at the boundary: units, quaternion order, the section frames against the server's kinematics."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from pdqik.proto.errors import InvalidTargetError
from pdqik.proto.ros2.messages import (
    DiagnosticLevel,
    PoseStampedValue,
    RobotState,
    RosTime,
    diagnostic_level,
    pose_from_ros,
    section_transform_m,
)
from pdqik.proto.status import WireStatus


def test_a_ros_pose_in_metres_becomes_a_target_in_millimetres_with_w_first():
    pose = pose_from_ros(PoseStampedValue(RosTime(0, 0), "", (0.0198, 0.0, 0.1485), (0.0, 0.0, 0.6, 0.8)))
    assert pose.position_mm == pytest.approx((19.8, 0.0, 148.5))
    assert pose.orientation_wxyz == (0.8, 0.0, 0.0, 0.6)


def test_a_non_finite_ros_pose_is_an_invalid_target_naming_it():
    with pytest.raises(InvalidTargetError, match="not a finite number"):
        pose_from_ros(PoseStampedValue(RosTime(0, 0), "", (math.nan, 0.0, 0.1), (0.0, 0.0, 0.0, 1.0)))


def test_ros_time_splits_nanoseconds_and_back():
    t = RosTime.from_ns(1_700_000_000_987_654_321)
    assert (t.sec, t.nanosec) == (1_700_000_000, 987_654_321) and t.to_ns() == 1_700_000_000_987_654_321


def _matrix(doubles):
    x, y, z, qx, qy, qz, qw = doubles
    r = np.array(
        [
            [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
            [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
            [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)],
        ]
    )
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = r, (x, y, z)
    return t


def test_section_frames_chain_to_the_servers_forward_kinematics_on_seeded_random_configurations(paper_robot):
    from pdqik.server.core.kinematics import forward_transforms

    rng = random.Random(3)
    lengths = paper_robot.lengths_mm()
    for _ in range(50):
        config = [v for _ in lengths for v in (rng.uniform(-1.7, 1.7), rng.uniform(-math.pi, math.pi))]
        config[0] = rng.choice([0.0, 1e-9, config[0]])  # the straight section too
        expected = forward_transforms(paper_robot, config)
        acc = np.eye(4)
        for i, length in enumerate(lengths):
            acc = acc @ _matrix(section_transform_m(config[2 * i], config[2 * i + 1], length))
            exp = expected[i].copy()
            exp[:3, 3] *= 1e-3  # mm -> m
            assert np.allclose(acc, exp, atol=1e-12)


def test_the_state_of_an_answer_in_ros_units():
    state = RobotState(
        (0.1, 0.2), (0.3, -0.4), ((1.0, -2.0), (3.0,)), (10.0, 20.0, 150.0), (1.0, 0.0, 0.0, 0.0)
    )
    assert state.joint_positions() == (0.1, 0.3, 0.2, -0.4)
    assert state.cable_positions_m() == pytest.approx((0.001, -0.002, 0.003))
    assert state.tip_doubles() == pytest.approx((0.01, 0.02, 0.15, 0.0, 0.0, 0.0, 1.0))
    assert len(state.tf_doubles((55.0, 55.0))) == 14


@pytest.mark.parametrize(
    ("status", "level"),
    [
        (WireStatus.OK, DiagnosticLevel.OK),
        (WireStatus.LIMITED, DiagnosticLevel.WARN),
        (WireStatus.STALE, DiagnosticLevel.STALE),
        (WireStatus.UNREACHABLE, DiagnosticLevel.ERROR),
        (WireStatus.UNSPECIFIED, DiagnosticLevel.ERROR),
    ],
)
def test_only_ok_is_a_diagnostic_ok(status, level):
    assert diagnostic_level(status) == level
