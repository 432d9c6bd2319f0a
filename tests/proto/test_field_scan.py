"""Best-effort field recovery from raw or broken protobuf bytes."""

from __future__ import annotations

import random

import pytest

from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.codec import peek_sequence
from pdqik.proto.field_scan import peek_varint_field

SEQUENCE = 0xDEAD_BEEF_1234


def _target_bytes(**overrides) -> bytes:
    fields = dict(
        protocol_version=2,
        robot_id="arm1",
        sequence=SEQUENCE,
        client_send_time_ns=-5,
        x_mm=1.5,
        qw=1.0,
        qz=1e-9,
    )
    fields.update(overrides)
    return pb.Target(**fields).SerializeToString()


def test_sequence_is_read_from_an_intact_target():
    assert peek_sequence(_target_bytes()) == SEQUENCE


def test_sequence_survives_every_truncation_after_its_own_field():
    data = _target_bytes()
    # Fields are serialized in number order, so the sequence ends where a message
    # holding only fields 1..3 ends.
    sequence_end = len(_target_bytes(client_send_time_ns=0, x_mm=0.0, qw=0.0, qz=0.0))
    for cut in range(len(data) + 1):
        expected = SEQUENCE if cut >= sequence_end else None
        assert peek_sequence(data[:cut]) == expected, cut


def test_the_largest_uint64_sequence_is_recovered():
    assert peek_sequence(_target_bytes(sequence=2**64 - 1)[:-2]) == 2**64 - 1


def test_a_repeated_field_yields_its_last_value_like_the_protobuf_parser():
    data = _target_bytes(sequence=1) + _target_bytes(sequence=2)
    assert peek_sequence(data) == pb.Target.FromString(data).sequence == 2


@pytest.mark.parametrize(
    "data",
    [b"", b"\x00", b"\xff" * 16, b"\x18" + b"\x80" * 11, b"\x1a\x05ab", b"\x1b", b"\x1f\x01"],
    ids=["empty", "field-zero", "overlong-tag", "overlong-value", "short-bytes", "group", "bad-type"],
)
def test_malformed_bytes_yield_no_sequence(data):
    assert peek_sequence(data) is None


def test_random_garbage_never_raises():
    rng = random.Random(7)
    for _ in range(2000):
        data = rng.randbytes(rng.randrange(0, 64))
        result = peek_varint_field(data, 3)
        assert result is None or 0 <= result < 2**64
