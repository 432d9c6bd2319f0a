"""The capacity benchmark's pre-encoded Targets: the bytes of the protocol's own encoder, cheaper."""

from __future__ import annotations

import random
import time

import pytest

from pdqik.bench.capacity_targets import (
    SEQUENCE_BASE,
    SEQUENCE_END,
    STAMP_BASE,
    STAMP_END,
    TargetStream,
    varint_bits_28,
    varint_bits_49,
)
from pdqik.bench.errors import BenchError
from pdqik.common.target_paths import circle
from pdqik.proto.codec import decode_target, encode_target
from pdqik.proto.pose import Pose


def _varint(value: int) -> bytes:
    out = bytearray()
    while value > 0x7F:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def _poses(count: int) -> list[Pose]:
    return [Pose(tuple(r[:3]), tuple(r[3:])) for r in circle(165.0, 0.5).poses()[:count]]


def test_the_fixed_length_varints_are_the_canonical_ones_over_their_whole_ranges():
    rng = random.Random(21)
    for value in [
        SEQUENCE_BASE,
        SEQUENCE_END - 1,
        *(rng.randrange(SEQUENCE_BASE, SEQUENCE_END) for _ in range(500)),
    ]:
        assert varint_bits_28(value).to_bytes(4, "little") == _varint(value)
    for value in [STAMP_BASE, STAMP_END - 1, *(rng.randrange(STAMP_BASE, STAMP_END) for _ in range(500))]:
        assert varint_bits_49(value).to_bytes(8, "little")[:7] == _varint(value)


def test_each_target_is_byte_for_byte_what_encode_target_writes_and_decodes_to_its_values():
    poses = _poses(7)  # the path wraps round after its last point
    epoch = 123_456_789
    stream = TargetStream("lt3", "cap3", poses, epoch)
    rng = random.Random(7)
    for k in range(20):
        now = epoch + rng.randrange(STAMP_BASE, STAMP_END)
        data = stream.next(now)
        assert data == encode_target("lt3", SEQUENCE_BASE + k, poses[k % 7], now - epoch, "cap3")
        target = decode_target(data, expected_robot_id="lt3")
        assert (target.sequence, target.client_send_time_ns, target.client_id) == (
            SEQUENCE_BASE + k,
            now - epoch,
            "cap3",
        )
        assert stream.monotonic_of(target.client_send_time_ns) == now
    assert stream.next_sequence == SEQUENCE_BASE + 20


def test_a_run_that_would_leave_the_fixed_lengths_is_refused_with_what_to_do():
    for epoch in (time.monotonic_ns(), time.monotonic_ns() - STAMP_END):  # client times too small, too large
        with pytest.raises(BenchError, match="outside the encoder's 7-byte range"):
            TargetStream("lt0", "cap0", _poses(2), epoch).check_room(10)
    from pdqik.bench.capacity_targets import epoch_now

    stream = TargetStream("lt0", "cap0", _poses(2), epoch_now())
    stream.check_room(10)
    with pytest.raises(BenchError, match=r"beyond 268435455; send fewer per run \(--seconds, --rate\)"):
        stream.check_room(SEQUENCE_END)


def test_a_stream_needs_a_path():
    with pytest.raises(BenchError, match="at least one pose"):
        TargetStream("lt0", "cap0", [], 0)
