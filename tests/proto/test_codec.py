"""Target encoding/decoding: round trips and every rejection path."""

from __future__ import annotations

import math
import random

import pytest

from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.codec import (
    QUATERNION_NORM_TOLERANCE,
    decode_error_reply,
    decode_target,
    encode_target,
    error_reply_for,
)
from pdqik.proto.errors import (
    DecodeError,
    InvalidClientIdError,
    InvalidTargetError,
    ProtocolError,
    TooLargeError,
    UnknownRobotError,
    UnsupportedVersionError,
)
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus

POSE_FIELDS = ("x_mm", "y_mm", "z_mm", "qw", "qx", "qy", "qz")


def _raw_target(**overrides) -> bytes:
    """A Target built field by field, bypassing encode_target's own checks."""
    fields = dict(
        protocol_version=2,
        robot_id="arm1",
        sequence=41,
        client_send_time_ns=9,
        x_mm=10.0,
        y_mm=-20.0,
        z_mm=150.0,
        qw=1.0,
        client_id="c1",
    )
    fields.update(overrides)
    return pb.Target(**fields).SerializeToString()


def _random_pose(rng: random.Random) -> Pose:
    position = tuple(rng.uniform(-500.0, 500.0) for _ in range(3))
    q = [rng.gauss(0.0, 1.0) for _ in range(4)]
    norm = math.sqrt(sum(c * c for c in q))
    return Pose(position, tuple(c / norm for c in q))  # type: ignore[arg-type]


def test_random_targets_round_trip():
    rng = random.Random(20240613)
    for _ in range(500):
        pose = _random_pose(rng)
        robot_id = "".join(rng.choices("abcXYZ019_-", k=rng.randint(1, 64)))
        sequence = rng.randrange(2**64)
        sent_ns = rng.randrange(-(2**63), 2**63)
        decoded = decode_target(encode_target(robot_id, sequence, pose, sent_ns, client_id="c1"))
        assert (decoded.robot_id, decoded.sequence) == (robot_id, sequence)
        assert decoded.client_send_time_ns == sent_ns
        assert decoded.protocol_version == 2
        assert decoded.pose.position_mm == pose.position_mm  # doubles travel exactly
        assert decoded.pose.orientation_wxyz == pytest.approx(pose.orientation_wxyz, abs=1e-15)


def test_decoded_quaternion_is_unit_norm_to_float_precision():
    rng = random.Random(3)
    for _ in range(200):
        scale = 1.0 + rng.uniform(-QUATERNION_NORM_TOLERANCE, QUATERNION_NORM_TOLERANCE)
        q = [c * scale for c in _random_pose(rng).orientation_wxyz]
        decoded = decode_target(_raw_target(**dict(zip(POSE_FIELDS[3:], q, strict=True))))
        norm_sq = math.fsum(c * c for c in decoded.pose.orientation_wxyz)
        assert norm_sq == pytest.approx(1.0, abs=1e-15)


def test_a_quaternion_just_inside_the_tolerance_is_normalised():
    scale = 1.0 + 0.99 * QUATERNION_NORM_TOLERANCE
    decoded = decode_target(_raw_target(qw=0.6 * scale, qz=0.8 * scale))
    assert decoded.pose.orientation_wxyz == pytest.approx((0.6, 0.0, 0.0, 0.8), abs=1e-15)


def test_an_exact_identity_quaternion_is_returned_unchanged():
    assert decode_target(_raw_target()).pose.orientation_wxyz == (1.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("scale", [1.0 + 1.01e-3, 1.0 - 1.01e-3, 0.5, 2.0])
def test_a_quaternion_outside_the_tolerance_is_rejected_with_its_norm(scale):
    with pytest.raises(InvalidTargetError, match=r"has norm .*allowed is 1 ± 0\.001") as info:
        decode_target(_raw_target(qw=scale))
    assert info.value.sequence == 41


def test_an_all_zero_quaternion_is_rejected_with_the_identity_hint():
    with pytest.raises(InvalidTargetError, match=r"norm 0;.*identity is \(1, 0, 0, 0\)"):
        decode_target(_raw_target(qw=0.0))


@pytest.mark.parametrize("field", POSE_FIELDS)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_values_are_rejected_naming_the_field(field, bad):
    expected = rf"sequence 41: {field} is {bad!r}; .*finite"
    with pytest.raises(InvalidTargetError, match=expected) as info:
        decode_target(_raw_target(**{field: bad}))
    assert info.value.sequence == 41
    assert info.value.status is WireStatus.INVALID_TARGET


def test_finite_positions_whose_sum_overflows_are_accepted():
    decoded = decode_target(_raw_target(x_mm=1.7e308, y_mm=1.7e308))
    assert decoded.pose.position_mm[:2] == (1.7e308, 1.7e308)


def test_garbage_bytes_raise_decode_error_without_sequence():
    expected = r"16-byte payload is not a valid pdqik\.v2\.Target"
    with pytest.raises(DecodeError, match=expected) as info:
        decode_target(b"\xff" * 16)
    assert info.value.sequence is None
    assert info.value.status is WireStatus.DECODE_ERROR


def test_truncated_bytes_raise_decode_error_with_the_recovered_sequence():
    data = encode_target("arm1", 1234, Pose((1.0, 2.0, 3.0), (0.0, 0.0, 0.0, 1.0)), 5, client_id="c1")
    with pytest.raises(DecodeError, match=r"check for truncation") as info:
        decode_target(data[:-3])
    assert info.value.sequence == 1234


def test_an_empty_payload_raises_decode_error():
    with pytest.raises(DecodeError, match=r"empty payload where a pdqik\.v2\.Target was expected"):
        decode_target(b"")


def test_another_protocol_version_is_rejected_naming_both_versions():
    expected = r"protocol_version 3, .*speaks version 2"
    with pytest.raises(UnsupportedVersionError, match=expected) as info:
        decode_target(_raw_target(protocol_version=3))
    assert info.value.sequence == 41
    assert info.value.status is WireStatus.UNSUPPORTED_VERSION


def test_a_v1_target_is_told_to_upgrade_to_protocol_2():
    v1 = _raw_target(protocol_version=1, client_id="")  # a v1 client sends no client_id
    with pytest.raises(
        UnsupportedVersionError, match=r"protocol_version 1.*upgrade the client to protocol 2"
    ):
        decode_target(v1)


def test_a_target_without_client_id_is_refused_naming_the_rule():
    with pytest.raises(InvalidClientIdError, match=r"client_id is empty \(not set\); protocol 2 requires"):
        decode_target(_raw_target(client_id=""))


def test_a_client_id_with_other_characters_is_refused_and_not_echoed():
    with pytest.raises(InvalidClientIdError, match=r"other characters") as info:
        decode_target(_raw_target(client_id="a/b"))
    assert info.value.client_id == ""


def test_an_over_long_payload_is_refused_before_decoding():
    with pytest.raises(TooLargeError, match=r"2000-byte Target payload is over the 1024-byte cap"):
        decode_target(b"\x08" * 2000)


def test_an_over_long_robot_id_is_too_large_and_echoed_cut_with_its_length():
    with pytest.raises(TooLargeError, match=r"robot_id 'x{64}'… \(900 chars\) is over the 64-character cap"):
        decode_target(_raw_target(robot_id="x" * 900), expected_robot_id="arm1")


def test_every_error_carries_the_valid_client_id_so_its_client_recognises_it():
    with pytest.raises(InvalidTargetError) as info:
        decode_target(_raw_target(qw=math.nan, client_id="me"))
    assert info.value.client_id == "me"
    truncated = _raw_target(client_id="me", robot_id="arm1")[:-3]
    with pytest.raises(DecodeError) as info2:
        decode_target(truncated)
    assert info2.value.client_id in ("me", "")  # best effort from the scan


def test_an_unset_protocol_version_is_explained():
    expected = r"protocol_version 0 \(0 means the field was not set\)"
    with pytest.raises(UnsupportedVersionError, match=expected):
        decode_target(_raw_target(protocol_version=0))


def test_a_target_for_another_robot_is_rejected_when_the_server_names_its_own():
    expected = r"for robot 'arm1', but this server serves 'arm2'"
    with pytest.raises(UnknownRobotError, match=expected) as info:
        decode_target(_raw_target(), expected_robot_id="arm2")
    assert info.value.sequence == 41
    assert info.value.status is WireStatus.UNKNOWN_ROBOT


def test_a_target_for_the_own_robot_passes_the_robot_check():
    assert decode_target(_raw_target(), expected_robot_id="arm1").robot_id == "arm1"


def test_unknown_fields_from_a_newer_client_are_ignored():
    extra = b"\xa0\x06\x07"  # field 100, varint 7: not in this version of the contract
    assert decode_target(_raw_target() + extra).sequence == 41


@pytest.mark.parametrize("sequence", [-1, 2**64])
def test_encode_rejects_a_sequence_outside_uint64(sequence):
    with pytest.raises(InvalidTargetError, match=rf"sequence {sequence} is outside 0\.\.2\*\*64-1"):
        encode_target("arm1", sequence, Pose((0.0, 0.0, 0.0)), 0, client_id="c1")


def test_encode_rejects_a_non_finite_pose_before_sending():
    with pytest.raises(InvalidTargetError, match=r"y_mm is nan"):
        encode_target("arm1", 1, Pose((0.0, math.nan, 0.0)), 0, client_id="c1")


def test_encode_rejects_a_non_unit_quaternion_before_sending():
    with pytest.raises(InvalidTargetError, match=r"has norm 2"):
        encode_target("arm1", 1, Pose((0.0, 0.0, 0.0), (2.0, 0.0, 0.0, 0.0)), 0, client_id="c1")


@pytest.mark.parametrize(
    "data",
    [b"\xff" * 8, _raw_target(protocol_version=3), _raw_target(qw=math.nan), _raw_target(qw=0.0)],
    ids=["garbage", "version", "nan", "zero-quaternion"],
)
def test_every_rejection_becomes_an_error_reply_with_its_status(data):
    with pytest.raises(ProtocolError) as info:
        decode_target(data, expected_robot_id="arm1")
    reply = decode_error_reply(error_reply_for("arm1", info.value))
    assert reply.status == info.value.status != WireStatus.OK
    assert reply.message == str(info.value)
    assert reply.robot_id == "arm1" and reply.protocol_version == 2
    assert reply.HasField("sequence") == (info.value.sequence is not None)
    if reply.HasField("sequence"):
        assert reply.sequence == 41
