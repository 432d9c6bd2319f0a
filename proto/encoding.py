"""The Zenoh encoding of every pdqik message: ``application/protobuf`` with the message's full
name as schema, e.g. ``application/protobuf;pdqik.v2.Solution``.

Publishers are declared with their encoding (so a put pays nothing for it) and replies pass
it; a receiver compares a sample's encoding with the one it expects (``matches``) before it
decodes, and counts and ignores a mismatch.
"""

from __future__ import annotations

import zenoh
from google.protobuf.message import Message

from pdqik.proto import pdqik_pb2 as pb


def encoding_of(message: type[Message]) -> zenoh.Encoding:
    """The encoding of a generated message class, e.g. ``encoding_of(pb.Solution)``."""
    return zenoh.Encoding.APPLICATION_PROTOBUF.with_schema(message.DESCRIPTOR.full_name)


TARGET = encoding_of(pb.Target)
SOLUTION = encoding_of(pb.Solution)
ERROR_REPLY = encoding_of(pb.ErrorReply)
SERVER_STATUS = encoding_of(pb.ServerStatus)
ROBOT_INFO = encoding_of(pb.RobotInfo)


def matches(encoding: zenoh.Encoding, expected: zenoh.Encoding) -> bool:
    """True when a received sample's ``encoding`` is ``expected`` (type and schema)."""
    return encoding == expected
