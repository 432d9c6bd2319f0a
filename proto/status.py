"""Python mirror of the wire ``Status`` enum.

The proto enum values carry a ``STATUS_`` prefix because proto3 enum values share
the package scope in C++ (``pdqik::v2::STATUS_OK``; ``OK`` alone is a common C/C++
macro). Python code uses these clean names instead; the values are identical, so
``int(WireStatus.X)`` can be assigned to any ``Status`` field and a received
field value converts with ``WireStatus(value)``. tests/proto/test_status.py
checks that this class and the proto enum stay in step.

The zero value is UNSPECIFIED (a field never set, an empty payload), never OK: OK moved
to 12 in protocol 2, every other value kept its protocol-1 number.
"""

from __future__ import annotations

from enum import IntEnum

#: Prefix of every value name of the proto ``Status`` enum.
PROTO_PREFIX = "STATUS_"


class WireStatus(IntEnum):
    """Outcome codes shared by Solution, ServerStatus and ErrorReply."""

    UNSPECIFIED = 0
    DEADLINE_MISSED = 1
    NOT_CONVERGED = 2
    UNREACHABLE = 3
    AT_BOUND = 4
    INVALID_TARGET = 5
    UNSUPPORTED_VERSION = 6
    UNKNOWN_ROBOT = 7
    DECODE_ERROR = 8
    STALE = 9
    SUPERSEDED = 10
    INTERNAL_ERROR = 11
    OK = 12
    LIMITED = 13
    SEARCHING = 14
    BUSY = 15
    TOO_LARGE = 16
    EXPIRED = 17

    @property
    def proto_name(self) -> str:
        """The value's name in pdqik.proto, e.g. ``"STATUS_OK"``."""
        return PROTO_PREFIX + self.name


def wire_status(value: int) -> WireStatus:
    """The WireStatus of a received enum value; an unknown one (a newer peer's) is INTERNAL_ERROR,
    which no receiver takes for success."""
    try:
        return WireStatus(value)
    except ValueError:
        return WireStatus.INTERNAL_ERROR
