"""Wire protocol.

Only the protobuf-free parts are exported here, so that ``import pdqik.proto`` (and
``pdqik.proto.pose``) stays cheap for solver code; the message codec lives in
``pdqik.proto.codec`` and the generated classes in ``pdqik.proto.pdqik_pb2``.
"""

from pdqik.proto.errors import (
    DecodeError,
    InvalidKeyPrefixError,
    InvalidRobotIdError,
    InvalidTargetError,
    ProtocolError,
    UnknownRobotError,
    UnsupportedVersionError,
)
from pdqik.proto.keys import RobotKeys
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.proto.version import PROTOCOL_VERSION

__all__ = [
    "PROTOCOL_VERSION",
    "DecodeError",
    "InvalidKeyPrefixError",
    "InvalidRobotIdError",
    "InvalidTargetError",
    "Pose",
    "ProtocolError",
    "RobotKeys",
    "UnknownRobotError",
    "UnsupportedVersionError",
    "WireStatus",
]
