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
from pdqik.proto.field_scan import peek_bytes_field, peek_varint_field
from pdqik.proto.version import PROTOCOL_VERSION, SUPPORTED_PROTOCOL_VERSIONS

_M = TypeVar("_M", bound=Message)
#: The messages that carry a protocol_version field (the ones decode_checked takes).
_Versioned = TypeVar("_Versioned", pb.Target, pb.Solution, pb.ServerStatus, pb.RobotInfo, pb.ErrorReply)
_TARGET_SEQUENCE_FIELD = pb.Target.DESCRIPTOR.fields_by_name["sequence"].number
_TARGET_CLIENT_ID_FIELD = pb.Target.DESCRIPTOR.fields_by_name["client_id"].number
_CLIENT_ID_CHARS = frozenset(b"abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")


def peek_sequence(data: bytes) -> int | None:
    """Best-effort Target.sequence from bytes that failed to decode (hint only; reads at most
    the first field_scan.SCAN_LIMIT_BYTES)."""
    return peek_varint_field(data, _TARGET_SEQUENCE_FIELD)


def peek_client_id(data: bytes) -> str:
    """Best-effort Target.client_id from bytes that failed to decode: a valid client id
    (1..64 of [A-Za-z0-9_-]) read from the first SCAN_LIMIT_BYTES, else ""."""
    raw = peek_bytes_field(data, _TARGET_CLIENT_ID_FIELD)
    if raw is None or not 0 < len(raw) <= 64 or not _CLIENT_ID_CHARS.issuperset(raw):
        return ""
    return raw.decode("ascii")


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
            client_id=peek_client_id(data),
        ) from None
    return msg


def check_version(version: int, name: str, sequence: int | None = None, client_id: str = "") -> None:
    """Raises UnsupportedVersionError unless ``version`` is supported."""
    if version in SUPPORTED_PROTOCOL_VERSIONS:
        return
    unset = " (0 means the field was not set)" if version == 0 else ""
    older = version < PROTOCOL_VERSION
    todo = (
        f"upgrade the client to protocol {PROTOCOL_VERSION} (pdqik.proto, package "
        f"{pb.DESCRIPTOR.package}: a client_id in every Target, per-client sequences from 1, "
        f"STATUS_OK = 12)"
        if older
        else f"this side is older: upgrade it, or speak protocol {PROTOCOL_VERSION}"
    )
    raise UnsupportedVersionError(
        f"{name} has protocol_version {version}{unset}, but this side speaks version "
        f"{PROTOCOL_VERSION} (supported: {sorted(SUPPORTED_PROTOCOL_VERSIONS)}); {todo}",
        sequence=sequence,
        client_id=client_id,
    )


def decode_checked(cls: type[_Versioned], data: bytes) -> _Versioned:
    """Parses ``data`` as ``cls`` and checks its protocol_version."""
    msg = parse_message(cls, data)
    check_version(msg.protocol_version, cls.DESCRIPTOR.name)
    return msg
