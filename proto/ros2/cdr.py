"""CDR (XCDR1, as ROS 2 sends it over DDS and rmw_zenoh) of the messages our ROS 2 faces use.

A payload is a 4-byte encapsulation header (``00 01 00 00``: plain CDR, little endian) and the
message's fields in order, each primitive aligned to its size counted from the end of the header;
a string is a uint32 length (with its NUL), the bytes and a NUL; a sequence a uint32 count and the
elements. The streamed messages have a fixed layout once their names are known (frame ids, joint
names): a ``Layout`` is their bytes with the variable slots (stamps, doubles) left open, so that
one answer costs a copy and a few ``pack_into`` calls. tests/proto/ros2/test_cdr.py checks every
encoder byte for byte against rosbags' serializer.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass

from pdqik.proto.errors import DecodeError
from pdqik.proto.ros2.messages import DiagnosticStatusValue, PoseStampedValue, RosTime

#: Plain CDR, little endian (XCDR1 PLAIN_CDR LE), options 0.
CDR_LE = b"\x00\x01\x00\x00"
#: A received PoseStamped longer than this is refused before decoding (bytes): the fixed part is
#: 76 bytes, the rest its frame id.
MAX_POSE_STAMPED_BYTES = 1024
_STAMP = struct.Struct("<iI")
_U32 = struct.Struct("<I")


class CdrWriter:
    """Appends CDR fields to a payload that starts with the encapsulation header."""

    __slots__ = ("buf",)

    def __init__(self) -> None:
        self.buf = bytearray(CDR_LE)

    def align(self, size: int) -> None:
        """Pads with zeros to a multiple of ``size`` bytes after the header."""
        self.buf += b"\x00" * (-(len(self.buf) - 4) % size)

    def u8(self, value: int) -> None:
        """One octet."""
        self.buf.append(value & 0xFF)

    def u32(self, value: int) -> None:
        """An aligned uint32."""
        self.align(4)
        self.buf += _U32.pack(value)

    def string(self, text: str) -> None:
        """A string: length with the NUL, UTF-8 bytes, NUL."""
        data = text.encode("utf-8")
        self.u32(len(data) + 1)
        self.buf += data + b"\x00"

    def stamp(self, time: RosTime) -> int:
        """A builtin_interfaces/Time; returns its offset (a slot for ``Layout``)."""
        self.align(4)
        at = len(self.buf)
        self.buf += _STAMP.pack(time.sec, time.nanosec)
        return at

    def doubles(self, values: Sequence[float]) -> int:
        """Consecutive aligned float64 values (no count); returns their offset."""
        self.align(8)
        at = len(self.buf)
        self.buf += struct.pack(f"<{len(values)}d", *values)
        return at

    def double_sequence(self, values: Sequence[float]) -> int:
        """A sequence<float64>: count, then the values; returns the values' offset."""
        self.u32(len(values))
        return self.doubles(values) if values else len(self.buf)

    def strings(self, texts: Sequence[str]) -> None:
        """A sequence<string>."""
        self.u32(len(texts))
        for text in texts:
            self.string(text)

    def header(self, time: RosTime, frame_id: str) -> int:
        """A std_msgs/Header; returns the offset of its stamp."""
        at = self.stamp(time)
        self.string(frame_id)
        return at

    def payload(self) -> bytes:
        """The payload so far."""
        return bytes(self.buf)


@dataclass(frozen=True, slots=True)
class Layout:
    """A message of fixed layout: its bytes with open slots for stamps and runs of doubles.

    Attributes:
        template: The payload with zeros in the slots.
        stamps: Offsets of the stamps (one per header).
        runs: (offset, count) of each run of doubles, in the order ``encode`` takes them.
    """

    template: bytes
    stamps: tuple[int, ...]
    runs: tuple[tuple[int, int], ...]

    @property
    def doubles(self) -> int:
        """How many doubles ``encode`` takes."""
        return sum(n for _, n in self.runs)

    def encode(self, time: RosTime, values: Sequence[float]) -> bytes:
        """The payload with every stamp set to ``time`` and the runs filled from ``values``."""
        buf = bytearray(self.template)
        for at in self.stamps:
            _STAMP.pack_into(buf, at, time.sec, time.nanosec)
        start = 0
        for at, n in self.runs:
            struct.pack_into(f"<{n}d", buf, at, *values[start : start + n])
            start += n
        return bytes(buf)


_ZERO = RosTime(0, 0)


def pose_stamped_layout(frame_id: str) -> Layout:
    """geometry_msgs/msg/PoseStamped: the doubles are position (x, y, z) m, orientation (x, y, z, w)."""
    w = CdrWriter()
    at = w.header(_ZERO, frame_id)
    run = w.doubles((0.0,) * 7)
    return Layout(w.payload(), (at,), ((run, 7),))


def joint_state_layout(frame_id: str, names: Sequence[str]) -> Layout:
    """sensor_msgs/msg/JointState with positions only (velocity and effort empty)."""
    w = CdrWriter()
    at = w.header(_ZERO, frame_id)
    w.strings(names)
    run = w.double_sequence((0.0,) * len(names))
    w.double_sequence(())
    w.double_sequence(())
    return Layout(w.payload(), (at,), ((run, len(names)),) if names else ())


def tf_message_layout(frames: Sequence[tuple[str, str]]) -> Layout:
    """tf2_msgs/msg/TFMessage of (parent frame, child frame) transforms; the doubles of each are its
    translation (x, y, z) m and rotation (x, y, z, w)."""
    w = CdrWriter()
    w.u32(len(frames))
    stamps, runs = [], []
    for parent, child in frames:
        stamps.append(w.header(_ZERO, parent))
        w.string(child)
        runs.append((w.doubles((0.0,) * 7), 7))
    return Layout(w.payload(), tuple(stamps), tuple(runs))


def encode_diagnostic_array(time: RosTime, frame_id: str, statuses: Sequence[DiagnosticStatusValue]) -> bytes:
    """diagnostic_msgs/msg/DiagnosticArray (small, at the status rate: no layout)."""
    w = CdrWriter()
    w.header(time, frame_id)
    w.u32(len(statuses))
    for status in statuses:
        w.u8(status.level)
        w.string(status.name)
        w.string(status.message)
        w.string(status.hardware_id)
        w.u32(len(status.values))
        for key, value in status.values:
            w.string(key)
            w.string(value)
    return w.payload()


def encode_pose_stamped(value: PoseStampedValue) -> bytes:
    """geometry_msgs/msg/PoseStamped of one value."""
    return pose_stamped_layout(value.frame_id).encode(
        value.stamp, (*value.position_m, *value.orientation_xyzw)
    )


def check_pose_stamped_size(size: int) -> None:
    """Refuses a received PoseStamped by its length alone (before it is copied).

    Raises:
        DecodeError: over MAX_POSE_STAMPED_BYTES.
    """
    if size > MAX_POSE_STAMPED_BYTES:
        raise DecodeError(
            f"PoseStamped of {size} bytes, allowed at most {MAX_POSE_STAMPED_BYTES}: "
            "send a frame id of a few characters"
        )


def decode_pose_stamped(data: bytes) -> PoseStampedValue:
    """A received geometry_msgs/msg/PoseStamped (either byte order).

    Raises:
        DecodeError: not a PoseStamped in plain CDR (names what is wrong).
    """
    check_pose_stamped_size(len(data))
    if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
        raise DecodeError(
            f"PoseStamped encapsulation {data[:2].hex() or 'missing'}, expected 0001 or 0000 "
            "(plain CDR, as ROS 2 publishes)"
        )
    order = "<" if data[1] == 1 else ">"
    try:
        sec, nanosec, length = struct.unpack_from(order + "iII", data, 4)
        end = 16 + length
        if length < 1 or end > len(data) or data[end - 1] != 0:
            raise DecodeError(f"PoseStamped frame_id length {length} does not fit its {len(data)} bytes")
        frame_id = bytes(data[16 : end - 1]).decode("utf-8")
        at = end + (-(end - 4) % 8)
        values = struct.unpack_from(order + "7d", data, at)
    except (struct.error, UnicodeDecodeError) as exc:
        raise DecodeError(f"PoseStamped of {len(data)} bytes does not decode: {exc}") from None
    if nanosec >= 1_000_000_000:
        raise DecodeError(f"PoseStamped stamp nanosec {nanosec}, allowed 0..999999999")
    return PoseStampedValue(RosTime(sec, nanosec), frame_id, values[:3], values[3:])
