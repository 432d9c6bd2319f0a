"""Best-effort reading of one field from raw protobuf bytes.

Protobuf parsing is all or nothing: a payload truncated in its last field is
rejected whole. The server still wants to tell the client which request failed,
so this scanner walks the top-level fields of the wire format by hand and keeps
the last value of one field seen before the first malformed byte. It never
raises and is used only on the error path, so it favours clarity over speed; its work
is bounded: it reads at most ``limit`` leading bytes (SCAN_LIMIT_BYTES unless told).
"""

from __future__ import annotations

_MAX_VARINT_BYTES = 10  # a 64-bit varint takes at most 10 bytes
_UINT64_MASK = (1 << 64) - 1
_VARINT, _FIXED64, _LENGTH_DELIMITED, _FIXED32 = 0, 1, 2, 5
#: Bytes read at most (the Target payload cap of proto/limits.py; not imported: no cycle).
SCAN_LIMIT_BYTES = 1024


def _read_varint(data: bytes, pos: int) -> tuple[int | None, int]:
    """Reads a base-128 varint at ``pos``.

    Returns:
        (value, position after it), or (None, pos) if it is truncated or longer
        than 10 bytes.
    """
    value = 0
    for i in range(_MAX_VARINT_BYTES):
        if pos + i >= len(data):
            return None, pos
        byte = data[pos + i]
        value |= (byte & 0x7F) << (7 * i)
        if byte < 0x80:
            # Like protobuf itself, keep the low 64 bits of an over-long value.
            return value & _UINT64_MASK, pos + i + 1
    return None, pos


def _skip_field(data: bytes, pos: int, wire_type: int) -> int | None:
    """Returns the position after a non-varint field's value, None if unknown."""
    if wire_type == _FIXED64:
        return pos + 8
    if wire_type == _FIXED32:
        return pos + 4
    if wire_type == _LENGTH_DELIMITED:
        length, pos = _read_varint(data, pos)
        return None if length is None else pos + length
    return None  # groups (3, 4) are not used by proto3; 6 and 7 are invalid


def _scan(data: bytes, field_number: int, limit: int) -> tuple[int | None, bytes | None]:
    """The last (varint value, length-delimited bytes) of ``field_number`` in the first ``limit``
    bytes of ``data``, up to the first malformed byte; None where not seen."""
    data = data[:limit]
    varint: int | None = None
    chunk: bytes | None = None
    pos, end = 0, len(data)
    while pos < end:
        tag, pos = _read_varint(data, pos)
        if tag is None or tag >> 3 == 0:
            break
        if tag & 7 == _VARINT:
            value, pos = _read_varint(data, pos)
            if value is None:
                break
            if tag >> 3 == field_number:
                varint = value
            continue
        start = pos
        next_pos = _skip_field(data, pos, tag & 7)
        if next_pos is None or next_pos > end:
            break
        if tag & 7 == _LENGTH_DELIMITED and tag >> 3 == field_number:
            _, value_start = _read_varint(data, start)
            chunk = data[value_start:next_pos]
        pos = next_pos
    return varint, chunk


def peek_varint_field(data: bytes, field_number: int, limit: int = SCAN_LIMIT_BYTES) -> int | None:
    """Recovers a top-level varint field from possibly malformed protobuf bytes.

    Args:
        data: The raw payload, possibly truncated or corrupt.
        field_number: The field to look for (e.g. 3 for Target.sequence).
        limit: Bytes read at most (the rest is not looked at).

    Returns:
        The field's last value seen before the bytes stop making sense, or None
        when it was not seen. For garbage input the value is only a hint.
    """
    return _scan(data, field_number, limit)[0]


def peek_bytes_field(data: bytes, field_number: int, limit: int = SCAN_LIMIT_BYTES) -> bytes | None:
    """Like peek_varint_field, for a length-delimited field (a string's UTF-8 bytes)."""
    return _scan(data, field_number, limit)[1]
