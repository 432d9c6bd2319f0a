"""Encoding and decoding of pdqik wire messages.

Thin functions around the generated classes in ``pdqik_pb2``. The Target path is
the hot one (every haptic tick, 1 kHz and more), so ``decode_target`` does one
parse, one version compare, one summed finiteness check and one norm, and builds
its result directly. The other decoders return the generated message classes.

Every decoder raises a ``ProtocolError`` subclass carrying ``status`` (the
WireStatus to answer with) and, where it could be read, ``sequence``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.errors import InvalidTargetError, ProtocolError, TooLargeError, UnknownRobotError
from pdqik.proto.limits import (
    MAX_STRING_CHARS,
    MAX_TARGET_AGE_MS,
    check_payload_size,
    clip,
    validate_client_id,
)
from pdqik.proto.messages import (  # re-exported: codec is the one import callers need
    decode_robot_info,
    decode_server_status,
    decode_solution,
    encode_robot_info,
    encode_server_status,
    encode_solution,
)
from pdqik.proto.parsing import (
    check_version,
    decode_checked,
    parse_message,
    peek_client_id,
    peek_sequence,
)
from pdqik.proto.pose import QUATERNION_NORM_TOLERANCE, Pose
from pdqik.proto.status import WireStatus
from pdqik.proto.version import PROTOCOL_VERSION

__all__ = [
    "QUATERNION_NORM_TOLERANCE",
    "DecodedTarget",
    "decode_error_reply",
    "decode_robot_info",
    "decode_server_status",
    "decode_solution",
    "decode_target",
    "encode_error_reply",
    "encode_robot_info",
    "encode_server_status",
    "encode_solution",
    "encode_target",
    "error_reply_for",
    "peek_client_id",
    "peek_sequence",
]


_POSE_FIELDS = ("x_mm", "y_mm", "z_mm", "qw", "qx", "qy", "qz")


@dataclass(frozen=True, slots=True)
class DecodedTarget:
    """A validated Target.

    Attributes:
        robot_id: Robot the target is meant for.
        sequence: Client-chosen sequence number (uint64).
        client_send_time_ns: Client clock at send in ns; only to be echoed.
        pose: Tip pose; position in mm, orientation normalised to unit norm.
        protocol_version: The sender's protocol version.
        client_id: The sending client (1..64 of [A-Za-z0-9_-]): whose target it is.
        max_age_ms: The oldest it may be when the server takes it up, ms (0: the server's
            default; a solve query: no limit).
    """

    robot_id: str
    sequence: int
    client_send_time_ns: int
    pose: Pose
    protocol_version: int
    client_id: str
    max_age_ms: float = 0.0


def check_max_age(max_age_ms: float, sequence: int | None) -> None:
    """Raises InvalidTargetError unless 0 <= ``max_age_ms`` <= MAX_TARGET_AGE_MS (a number)."""
    if not 0.0 <= max_age_ms <= MAX_TARGET_AGE_MS:
        raise InvalidTargetError(
            f"Target sequence {sequence}: max_age_ms is {max_age_ms!r}; allowed 0 (the server's "
            f"default) to {MAX_TARGET_AGE_MS:g} ms; send the oldest a target may be when the "
            f"server takes it up",
            sequence=sequence,
        )


def _check_pose_values(values: tuple[float, ...], sequence: int | None) -> float:
    """Validates (x, y, z, qw, qx, qy, qz) and returns the quaternion norm.

    Raises:
        InvalidTargetError: a non-finite value or a norm outside 1 ± tolerance.
    """
    # One isfinite on the sum catches any NaN/inf (they propagate) in the common
    # case; only a failing sum pays for the per-field search (which also lets a
    # sum that merely overflowed through).
    if not math.isfinite(sum(values)):
        for name, value in zip(_POSE_FIELDS, values, strict=True):
            if not math.isfinite(value):
                raise InvalidTargetError(
                    f"Target sequence {sequence}: {name} is {value!r}; all of "
                    f"{', '.join(_POSE_FIELDS)} must be finite numbers; check the "
                    f"pose source of the client",
                    sequence=sequence,
                )
    w, x, y, z = values[3:]
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if not abs(norm - 1.0) <= QUATERNION_NORM_TOLERANCE:
        raise InvalidTargetError(
            f"Target sequence {sequence}: quaternion (qw, qx, qy, qz) = "
            f"({w!r}, {x!r}, {y!r}, {z!r}) has norm {norm:.6g}; allowed is "
            f"1 ± {QUATERNION_NORM_TOLERANCE:g} (renormalised within that); send a "
            f"unit quaternion, identity is (1, 0, 0, 0), not all zeros",
            sequence=sequence,
        )
    return norm


def encode_target(
    robot_id: str,
    sequence: int,
    pose: Pose,
    client_send_time_ns: int,
    client_id: str,
    max_age_ms: float = 0.0,
) -> bytes:
    """Serializes a Target at the current PROTOCOL_VERSION.

    Args:
        robot_id: Robot the target is for (the key's robot id).
        sequence: Strictly increasing per client_id, 0 <= sequence < 2**64.
        pose: Tip pose; position in mm, quaternion within 1 ± tolerance of unit.
        client_send_time_ns: Client monotonic clock in ns (any epoch); echoed back, and the
            server ages the target by it.
        client_id: The sending client, 1..64 of [A-Za-z0-9_-].
        max_age_ms: The oldest the target may be when the server takes it up, ms, 0 to
            MAX_TARGET_AGE_MS (0: the server's default, RobotInfo.max_target_age_ms).

    Returns:
        The serialized Target.

    Raises:
        InvalidTargetError: non-finite pose, non-unit quaternion, a sequence outside uint64
            or a max_age_ms out of range; checked here so the client fails before sending.
        InvalidClientIdError, TooLargeError: a client_id that is not 1..64 of [A-Za-z0-9_-].
    """
    validate_client_id(client_id, sequence)
    if not 0 <= sequence <= 0xFFFF_FFFF_FFFF_FFFF:
        raise InvalidTargetError(
            f"sequence {sequence} is outside 0..2**64-1; use a non-negative "
            f"counter that increases by one per target",
            sequence=None,
        )
    (x, y, z), (qw, qx, qy, qz) = pose.position_mm, pose.orientation_wxyz
    _check_pose_values((x, y, z, qw, qx, qy, qz), sequence)
    check_max_age(max_age_ms, sequence)
    return pb.Target(
        protocol_version=PROTOCOL_VERSION,
        robot_id=robot_id,
        sequence=sequence,
        client_send_time_ns=client_send_time_ns,
        x_mm=x,
        y_mm=y,
        z_mm=z,
        qw=qw,
        qx=qx,
        qy=qy,
        qz=qz,
        client_id=client_id,
        max_age_ms=max_age_ms,
    ).SerializeToString()


def decode_target(data: bytes, *, expected_robot_id: str | None = None) -> DecodedTarget:
    """Decodes and validates a Target; the quaternion comes back unit-norm.

    Args:
        data: The received payload.
        expected_robot_id: If given, the robot id the target must name (the
            server's own); None skips the check.

    Returns:
        The validated target.

    Raises:
        TooLargeError: a payload over MAX_TARGET_PAYLOAD_BYTES (checked before parsing), or a
            robot_id or client_id over MAX_STRING_CHARS.
        DecodeError: empty or undecodable bytes (``sequence`` is a best-effort
            hint recovered from the raw bytes, or None).
        UnsupportedVersionError: protocol_version is not supported.
        UnknownRobotError: robot_id differs from ``expected_robot_id``.
        InvalidClientIdError: client_id missing or with other characters.
        InvalidTargetError: NaN/inf values, a quaternion norm outside
            1 ± QUATERNION_NORM_TOLERANCE, or a max_age_ms outside 0..MAX_TARGET_AGE_MS.

    Every error carries the sequence and, when it is valid, the client_id, so that the
    ErrorReply reaches its client.
    """
    check_payload_size(len(data))
    msg = parse_message(pb.Target, data)
    seq = msg.sequence
    try:
        client_id = validate_client_id(msg.client_id, seq)
    except ProtocolError as err:
        client_error: ProtocolError | None = err
        client_id = ""
    else:
        client_error = None
    if msg.protocol_version != PROTOCOL_VERSION:
        check_version(msg.protocol_version, "Target", seq, client_id)
    if client_error is not None:
        raise client_error
    _check_robot_id(msg.robot_id, expected_robot_id, seq, client_id)
    values = (msg.x_mm, msg.y_mm, msg.z_mm, msg.qw, msg.qx, msg.qy, msg.qz)
    try:
        norm = _check_pose_values(values, seq)
        check_max_age(msg.max_age_ms, seq)
    except ProtocolError as err:
        err.client_id = client_id
        raise
    x, y, z, w, qx, qy, qz = values
    if norm != 1.0:
        w, qx, qy, qz = w / norm, qx / norm, qy / norm, qz / norm
    return DecodedTarget(
        msg.robot_id,
        seq,
        msg.client_send_time_ns,
        Pose((x, y, z), (w, qx, qy, qz)),
        msg.protocol_version,
        client_id,
        msg.max_age_ms,
    )


def _check_robot_id(robot_id: str, expected: str | None, seq: int, client_id: str) -> None:
    """Raises TooLargeError for a robot_id over the cap, UnknownRobotError when it is not
    ``expected`` (None: any id within the cap)."""
    if len(robot_id) > MAX_STRING_CHARS:
        raise TooLargeError(
            f"Target sequence {seq}: robot_id {clip(robot_id)} is over the {MAX_STRING_CHARS}-character "
            f"cap; send the id of the robot the key names",
            sequence=seq,
            client_id=client_id,
        )
    if expected is not None and robot_id != expected:
        raise UnknownRobotError(
            f"Target sequence {seq} is for robot {clip(robot_id)}, but this server "
            f"serves {expected!r}; publish on that robot's key with its id",
            sequence=seq,
            client_id=client_id,
        )


def encode_error_reply(
    robot_id: str, status: WireStatus, message: str, sequence: int | None = None, client_id: str = ""
) -> bytes:
    """Serializes an ErrorReply; ``sequence`` None leaves the field absent.

    Args:
        robot_id: The server's robot id.
        status: Why the request was rejected.
        message: What was wrong and what to do.
        sequence: The rejected request's sequence, when known.
        client_id: The rejected request's client id, when known ("" = not).

    Returns:
        The serialized ErrorReply.
    """
    reply = pb.ErrorReply(
        protocol_version=PROTOCOL_VERSION,
        robot_id=robot_id,
        status=cast("pb.Status", int(status)),  # the wire enum is an int; the stub wants pb.Status
        message=message,
        client_id=client_id,
    )
    if sequence is not None:
        reply.sequence = sequence
    return reply.SerializeToString()


def error_reply_for(robot_id: str, error: ProtocolError) -> bytes:
    """Serializes the ErrorReply answering a ProtocolError (status, text, sequence, client id)."""
    return encode_error_reply(robot_id, error.status, str(error), error.sequence, error.client_id)


def decode_error_reply(data: bytes) -> pb.ErrorReply:
    """Decodes an ErrorReply. Raises DecodeError or UnsupportedVersionError."""
    return decode_checked(pb.ErrorReply, data)
