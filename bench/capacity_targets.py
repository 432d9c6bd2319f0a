"""The capacity benchmark's Targets, encoded ahead of the run: one struct call and one join each.

A Target is protobuf: its fields in order, each a key and a value. Of a streamed Target only
the sequence (field 3) and the client send time (field 4) change; the protocol version and robot
id (fields 1, 2), the pose (5 to 11, one of the path's points) and the client id (12) are
encoded once per robot and path point. The two varying fields are varints, whose length
depends on the value; to give them a fixed length, and so one ``struct`` format, sequences
start at SEQUENCE_BASE (2**21: four bytes up to 2**28) and client times run on an epoch
2**42 ns before the run (seven bytes for the next six days), which the protocol allows: a
client's sequences may start anywhere above 0 and its clock's epoch is its own. The bytes are
those of ``pdqik.proto.codec.encode_target`` (tests/bench/test_capacity_targets.py checks it),
so the server does exactly the work a RobotClient's Target costs it.

Cost per Target, measured on the 2-vCPU machine: about 1.7 us (the protobuf encoder: 7 us).
"""

from __future__ import annotations

import struct
import time
from collections.abc import Sequence

from pdqik.bench.errors import BenchError
from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.pose import Pose
from pdqik.proto.version import PROTOCOL_VERSION

#: The first sequence of every robot: the smallest with a 4-byte varint.
SEQUENCE_BASE = 1 << 21
#: One above the last sequence with a 4-byte varint.
SEQUENCE_END = 1 << 28
#: Client send times are ``time.monotonic_ns() - epoch``, in [STAMP_BASE, STAMP_END): 7-byte varints.
STAMP_BASE = 1 << 42
STAMP_END = 1 << 49
_SEQUENCE_KEY = 3 << 3  # field 3, varint
_STAMP_KEY = 4 << 3  # field 4, varint
# sequence key, 4 varint bytes, stamp key, 7 varint bytes + the first byte of the pose's fields
_VARYING = struct.Struct("<BIBQ")


def varint_bits_28(value: int) -> int:
    """The 4-byte varint of ``value`` (2**21 <= value < 2**28) as a little-endian uint32."""
    return (
        (value & 0x7F)
        | ((value & 0x3F80) << 1)
        | ((value & 0x1FC000) << 2)
        | ((value & 0xFE00000) << 3)
        | 0x808080
    )


def varint_bits_49(value: int) -> int:
    """The 7-byte varint of ``value`` (2**42 <= value < 2**49) in the low 7 bytes of a uint64."""
    return (
        (value & 0x7F)
        | ((value & 0x3F80) << 1)
        | ((value & 0x1FC000) << 2)
        | ((value & 0xFE00000) << 3)
        | ((value & 0x7F0000000) << 4)
        | ((value & 0x3F800000000) << 5)
        | ((value & 0x1FC0000000000) << 6)
        | 0x808080808080
    )


class TargetStream:
    """One robot's Targets along a path, encoded but for sequence and send time.

    Args:
        robot_id: The robot's id.
        client_id: The client's id (1..64 of [A-Za-z0-9_-]).
        poses: The path, one pose per Target, repeated from the start when it ends.
        epoch_ns: time.monotonic_ns() - STAMP_BASE at the start of the run: client send times
            are taken relative to it.

    Attributes:
        next_sequence: The sequence of the next Target.
    """

    def __init__(self, robot_id: str, client_id: str, poses: Sequence[Pose], epoch_ns: int) -> None:
        if not poses:
            raise BenchError("a target stream needs at least one pose; pass a path of one or more points")
        self.robot_id, self.client_id, self.epoch_ns = robot_id, client_id, epoch_ns
        self._head = pb.Target(protocol_version=PROTOCOL_VERSION, robot_id=robot_id).SerializeToString()
        tail = pb.Target(client_id=client_id).SerializeToString()
        self._first: list[int] = []
        self._rest: list[bytes] = []
        for pose in poses:
            fields = _pose_fields(pose)
            self._first.append(fields[0])
            self._rest.append(fields[1:] + tail)
        self._count = len(poses)
        self.next_sequence = SEQUENCE_BASE
        self._point = 0

    def stamp_of(self, monotonic_ns: int) -> int:
        """The client send time of a Target sent at ``monotonic_ns``."""
        return monotonic_ns - self.epoch_ns

    def monotonic_of(self, stamp: int) -> int:
        """time.monotonic_ns() of a client send time (the inverse of stamp_of)."""
        return stamp + self.epoch_ns

    def check_room(self, targets: int) -> None:
        """Raises BenchError unless ``targets`` more Targets keep the fixed-length encoding."""
        stamp = self.stamp_of(time.monotonic_ns())
        if not STAMP_BASE <= stamp < STAMP_END - 10**12:
            raise BenchError(f"client time {stamp} ns is outside the encoder's 7-byte range; start a new run")
        if self.next_sequence + targets >= SEQUENCE_END:
            raise BenchError(
                f"{targets} more targets would take sequence {self.next_sequence + targets} beyond "
                f"{SEQUENCE_END - 1}; send fewer per run (--seconds, --rate)"
            )

    def next(self, monotonic_ns: int) -> bytes:
        """The next Target, sent at ``monotonic_ns``: its bytes (the sequence moves on)."""
        seq, k = self.next_sequence, self._point
        self.next_sequence, self._point = seq + 1, (k + 1) % self._count
        varying = _VARYING.pack(
            _SEQUENCE_KEY,
            varint_bits_28(seq),
            _STAMP_KEY,
            varint_bits_49(monotonic_ns - self.epoch_ns) | (self._first[k] << 56),
        )
        return b"".join((self._head, varying, self._rest[k]))


def _pose_fields(pose: Pose) -> bytes:
    (x, y, z), (qw, qx, qy, qz) = pose.position_mm, pose.orientation_wxyz
    fields = pb.Target(x_mm=x, y_mm=y, z_mm=z, qw=qw, qx=qx, qy=qy, qz=qz).SerializeToString()
    if not fields:
        raise BenchError(f"pose {pose} encodes to nothing (all zeros); a target needs a unit quaternion")
    return fields


def epoch_now() -> int:
    """An epoch that puts the client times of the next days in the 7-byte range."""
    return time.monotonic_ns() - STAMP_BASE
