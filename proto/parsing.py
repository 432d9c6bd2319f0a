"""Parsing helpers shared by the codec modules: bytes to message, version check.

Every failure becomes a ProtocolError subclass; undecodable Target bytes keep a
best-effort sequence number so that the server can still address its ErrorReply.
"""

from __future__ import annotations

from typing import TypeVar

from google.protobuf.message import DecodeError as _PbDecodeError
from google.protobuf.message import Message

from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.errors import DecodeError, UnsupportedVersionError
from pdqik.proto.field_scan import peek_varint_field
from pdqik.proto.version import PROTOCOL_VERSION, SUPPORTED_PROTOCOL_VERSIONS

_M = TypeVar("_M", bound=Message)
#: The messages that carry a protocol_version field (the ones decode_checked takes).
_Versioned = TypeVar("_Versioned", pb.Target, pb.Solution, pb.ServerStatus, pb.RobotInfo, pb.ErrorReply)
_TARGET_SEQUENCE_FIELD = pb.Target.DESCRIPTOR.fields_by_name["sequence"].number


def peek_sequence(data: bytes) -> int | None:
    """Best-effort Target.sequence from bytes that failed to decode (hint only)."""
    return peek_varint_field(data, _TARGET_SEQUENCE_FIELD)


def parse_message(cls: type[_M], data: bytes) -> _M:
    """Parses ``data`` as ``cls``, raising DecodeError (with a sequence hint)."""
    name = cls.DESCRIPTOR.full_name
    if not data:
        raise DecodeError(f"empty payload where a {name} was expected; send a serialized {name}")
    msg = cls()
    try:
        msg.ParseFromString(data)
    except _PbDecodeError as exc:
        raise DecodeError(
            f"{len(data)}-byte payload is not a valid {name} ({exc}); "
            f"send bytes produced by {name}.SerializeToString() and check for truncation",
            sequence=peek_sequence(data),
        ) from None
    return msg


def check_version(version: int, name: str, sequence: int | None = None) -> None:
    """Raises UnsupportedVersionError unless ``version`` is supported."""
    if version in SUPPORTED_PROTOCOL_VERSIONS:
        return
    unset = " (0 means the field was not set)" if version == 0 else ""
    raise UnsupportedVersionError(
        f"{name} has protocol_version {version}{unset}, but this side speaks version "
        f"{PROTOCOL_VERSION} (supported: {sorted(SUPPORTED_PROTOCOL_VERSIONS)}); set "
        f"protocol_version = {PROTOCOL_VERSION} (PROTOCOL_VERSION_CURRENT) or use a "
        f"client built from the same pdqik.proto version",
        sequence=sequence,
    )


def decode_checked(cls: type[_Versioned], data: bytes) -> _Versioned:
    """Parses ``data`` as ``cls`` and checks its protocol_version."""
    msg = parse_message(cls, data)
    check_version(msg.protocol_version, cls.DESCRIPTOR.name)
    return msg
