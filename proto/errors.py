"""Errors of the wire protocol.

Every error a received payload can cause is a ProtocolError. Each class names the
``WireStatus`` that the server answers with, and carries the request's sequence
number when it could be read, so that a server turns any of them into an
ErrorReply in one place::

    except ProtocolError as err:
        reply = encode_error_reply(robot_id, err.status, str(err), err.sequence)
"""

from __future__ import annotations

from pdqik.proto.status import WireStatus


class ProtocolError(Exception):
    """Root of the errors raised while decoding or validating wire messages.

    Attributes:
        sequence: The request's sequence number when it could be read from the
            payload, else None. For undecodable payloads it is a best-effort
            recovery (see codec.peek_sequence), good for an ErrorReply only.
        client_id: The request's client id when it could be read (a valid one only),
            else "": the ErrorReply echoes it so that its client recognises it.
        status: The WireStatus to report to the sender.
    """

    status: WireStatus = WireStatus.DECODE_ERROR

    def __init__(self, message: str, *, sequence: int | None = None, client_id: str = "") -> None:
        super().__init__(message)
        self.sequence = sequence
        self.client_id = client_id


class DecodeError(ProtocolError):
    """The payload is not a decodable message of the expected type."""

    status = WireStatus.DECODE_ERROR


class UnsupportedVersionError(ProtocolError):
    """The message's protocol_version is not one this side supports."""

    status = WireStatus.UNSUPPORTED_VERSION


class InvalidTargetError(ProtocolError):
    """A Target has non-finite values or a quaternion far from unit norm."""

    status = WireStatus.INVALID_TARGET


class UnknownRobotError(ProtocolError):
    """A Target names a robot other than the one it was sent to."""

    status = WireStatus.UNKNOWN_ROBOT


class InvalidClientIdError(ProtocolError, ValueError):
    """A Target's client_id is missing or has characters outside [A-Za-z0-9_-] (also a ValueError)."""

    status = WireStatus.INVALID_TARGET


class TooLargeError(ProtocolError, ValueError):
    """A payload or a string field is longer than its cap (also a ValueError)."""

    status = WireStatus.TOO_LARGE


class OutOfOrderError(ProtocolError):
    """A Target's sequence is not above the last one taken from its client."""

    status = WireStatus.SUPERSEDED


class BusyError(ProtocolError):
    """The server is over a cap (clients per robot, queries per tick)."""

    status = WireStatus.BUSY


class InvalidRobotIdError(ProtocolError, ValueError):
    """A robot id that cannot be a Zenoh key chunk (also a ValueError)."""

    status = WireStatus.UNKNOWN_ROBOT


class InvalidKeyPrefixError(ProtocolError, ValueError):
    """A key prefix that is not one or more plain Zenoh key chunks."""

    status = WireStatus.INTERNAL_ERROR


class InternalServerError(ProtocolError):
    """The server failed while answering a valid request (a bug; the message says where)."""

    status = WireStatus.INTERNAL_ERROR
