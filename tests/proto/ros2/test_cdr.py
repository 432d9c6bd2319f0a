"""Our hand-written CDR against rosbags' serializer, byte for byte, and the PoseStamped decoder."""

from __future__ import annotations

import math
import random

import pytest
from rosbags.typesys import Stores, get_typestore

from pdqik.proto.errors import DecodeError
from pdqik.proto.ros2 import cdr
from pdqik.proto.ros2.messages import DiagnosticLevel, DiagnosticStatusValue, PoseStampedValue, RosTime

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types


def _header(time: RosTime, frame: str):
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=time.sec, nanosec=time.nanosec), frame_id=frame
    )


def _pose(values):
    p = T["geometry_msgs/msg/Point"](x=values[0], y=values[1], z=values[2])
    q = T["geometry_msgs/msg/Quaternion"](x=values[3], y=values[4], z=values[5], w=values[6])
    return T["geometry_msgs/msg/Pose"](position=p, orientation=q)


def _rosbags(msg, typename: str) -> bytes:
    return bytes(TS.serialize_cdr(msg, typename))


@pytest.mark.parametrize("frame", ["", "b", "paper3_base", "a" * 7, "ünï"])
def test_pose_stamped_is_byte_for_byte_rosbags_for_any_frame_length(frame):
    rng = random.Random(len(frame))
    values = tuple(rng.uniform(-1, 1) for _ in range(7))
    time = RosTime(1_700_000_000 + rng.randrange(10**6), rng.randrange(10**9))
    ours = cdr.pose_stamped_layout(frame).encode(time, values)
    theirs = _rosbags(
        T["geometry_msgs/msg/PoseStamped"](header=_header(time, frame), pose=_pose(values)),
        "geometry_msgs/msg/PoseStamped",
    )
    assert ours == theirs


@pytest.mark.parametrize(
    "names", [(), ("s1_theta",), ("a_theta", "a_phi", "bb_theta", "bb_phi", "c_theta", "ccc_phi")]
)
def test_joint_state_is_byte_for_byte_rosbags(names):
    import numpy as np

    positions = tuple(0.1 * (i + 1) for i in range(len(names)))
    time = RosTime(12, 345)
    ours = cdr.joint_state_layout("paper3_base", names).encode(time, positions)
    msg = T["sensor_msgs/msg/JointState"](
        header=_header(time, "paper3_base"),
        name=list(names),
        position=np.array(positions, dtype=np.float64),
        velocity=np.array([], dtype=np.float64),
        effort=np.array([], dtype=np.float64),
    )
    assert ours == _rosbags(msg, "sensor_msgs/msg/JointState")


def test_tf_message_of_three_sections_is_byte_for_byte_rosbags():
    frames = (("r_base", "r_section1"), ("r_section1", "r_section2"), ("r_section2", "r_section3"))
    values = tuple(float(i) / 7 for i in range(21))
    time = RosTime(99, 7)
    ours = cdr.tf_message_layout(frames).encode(time, values)
    transforms = []
    for k, (parent, child) in enumerate(frames):
        v = values[7 * k : 7 * k + 7]
        transforms.append(
            T["geometry_msgs/msg/TransformStamped"](
                header=_header(time, parent),
                child_frame_id=child,
                transform=T["geometry_msgs/msg/Transform"](
                    translation=T["geometry_msgs/msg/Vector3"](x=v[0], y=v[1], z=v[2]),
                    rotation=T["geometry_msgs/msg/Quaternion"](x=v[3], y=v[4], z=v[5], w=v[6]),
                ),
            )
        )
    assert ours == _rosbags(T["tf2_msgs/msg/TFMessage"](transforms=transforms), "tf2_msgs/msg/TFMessage")


def test_diagnostic_array_is_byte_for_byte_rosbags():
    statuses = (
        DiagnosticStatusValue(
            DiagnosticLevel.WARN, "pdq/paper3", "LIMITED", "paper3", (("answered", "12"), ("p99_us", "81.5"))
        ),
        DiagnosticStatusValue(DiagnosticLevel.OK, "x", "", "", ()),
    )
    time = RosTime(5, 6)
    ours = cdr.encode_diagnostic_array(time, "", statuses)
    kv = T["diagnostic_msgs/msg/KeyValue"]
    msg = T["diagnostic_msgs/msg/DiagnosticArray"](
        header=_header(time, ""),
        status=[
            T["diagnostic_msgs/msg/DiagnosticStatus"](
                level=int(s.level),
                name=s.name,
                message=s.message,
                hardware_id=s.hardware_id,
                values=[kv(key=k, value=v) for k, v in s.values],
            )
            for s in statuses
        ],
    )
    assert ours == _rosbags(msg, "diagnostic_msgs/msg/DiagnosticArray")


def test_a_pose_stamped_from_rosbags_decodes_to_its_values_in_either_byte_order():
    values = (0.01, -0.02, 0.15, 0.0, 0.0, math.sin(0.2), math.cos(0.2))
    msg = T["geometry_msgs/msg/PoseStamped"](header=_header(RosTime(3, 4), "paper3_base"), pose=_pose(values))
    for data in (
        bytes(TS.serialize_cdr(msg, "geometry_msgs/msg/PoseStamped")),
        bytes(TS.serialize_cdr(msg, "geometry_msgs/msg/PoseStamped", little_endian=False)),
    ):
        got = cdr.decode_pose_stamped(data)
        assert got == PoseStampedValue(RosTime(3, 4), "paper3_base", values[:3], values[3:])


def test_encode_then_decode_is_the_identity_on_seeded_random_poses():
    rng = random.Random(7)
    for _ in range(200):
        frame = "".join(rng.choice("abc_01") for _ in range(rng.randrange(0, 20)))
        value = PoseStampedValue(
            RosTime(rng.randrange(2**31), rng.randrange(10**9)),
            frame,
            tuple(rng.uniform(-1, 1) for _ in range(3)),
            tuple(rng.uniform(-1, 1) for _ in range(4)),
        )
        assert cdr.decode_pose_stamped(cdr.encode_pose_stamped(value)) == value


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (b"", "encapsulation"),
        (b"\x00\x07\x00\x00" + bytes(80), "encapsulation"),
        (cdr.CDR_LE + bytes(8) + b"\xff\x00\x00\x00", "frame_id length"),
        (cdr.CDR_LE + bytes(8) + b"\x01\x00\x00\x00\x00", "does not decode"),
        (cdr.CDR_LE + bytes(2000), "at most 1024"),
    ],
)
def test_a_malformed_pose_stamped_is_a_named_decode_error(data, match):
    with pytest.raises(DecodeError, match=match):
        cdr.decode_pose_stamped(data)


def test_a_stamp_with_nanoseconds_beyond_a_second_is_refused():
    data = cdr.pose_stamped_layout("f").encode(RosTime(1, 1_500_000_000), (0.0,) * 7)
    with pytest.raises(DecodeError, match="nanosec"):
        cdr.decode_pose_stamped(data)
