"""rmw_zenoh's data plane: the key expression of a topic and the attachment of every sample.

The format follows rmw_zenoh_cpp 0.2.4 and later (ROS 2 Jazzy; 0.1.2+ on Humble, and the Kilted
and Rolling releases), docs/design.md of ros2/rmw_zenoh:

* key: ``<domain_id>/<fully qualified topic name without its leading '/'>/<DDS type name>/<RIHS01
  type hash>``, e.g. ``0/pdq/paper3/joint_states/sensor_msgs::msg::dds_::JointState_/RIHS01_a13e...``;
* payload: the message in CDR with its encapsulation header (cdr.py);
* attachment, 33 bytes (zenoh-ext serialization of an int64, an int64 and a uint8[16]): the
  publisher's sequence number (int64 LE, from 1), the source timestamp (int64 LE, ns since 1970
  UTC), the GID's length (one byte, 16) and the publisher's GID (16 bytes).

Not covered: the liveliness tokens of rmw_zenoh's graph cache (``@ros2_lv/...``), so ``ros2 topic
list`` and ``ros2 node list`` on rmw_zenoh do not show our publishers and subscriber (the data
flows: rmw_zenoh declares its subscribers and publishers with plain Zenoh, which routes on keys);
QoS negotiation (none in Zenoh) and TRANSIENT_LOCAL (our topics are volatile); the older
key-value attachment of rmw_zenoh_cpp before 0.2.4 (Jazzy) / 0.1.2 (Humble); Humble's key, which
has ``TypeHashNotSupported`` where the hash is: our subscription takes any hash, our publications
carry Jazzy's.
"""

from __future__ import annotations

import secrets
import struct
from dataclasses import dataclass

from pdqik.proto.errors import DecodeError
from pdqik.proto.ros2.names import RosType, Topic

#: The rmw_zenoh_cpp release whose format this module follows.
RMW_ZENOH_RELEASE = "rmw_zenoh_cpp 0.2.4 (ROS 2 Jazzy)"
GID_BYTES = 16
_ATTACHMENT = struct.Struct(f"<qqB{GID_BYTES}s")
ATTACHMENT_BYTES = _ATTACHMENT.size  # 33


def topic_key(domain_id: int, topic: Topic, *, any_hash: bool = False) -> str:
    """The key expression of ``topic`` on ``domain_id``; ``any_hash`` puts ``*`` for the hash (a
    subscription that also takes publishers of other type-hash versions)."""
    return type_key(domain_id, topic.name, topic.type, any_hash=any_hash)


def type_key(domain_id: int, name: str, ros_type: RosType, *, any_hash: bool = False) -> str:
    """The key expression of topic ``name`` (fully qualified) of type ``ros_type``."""
    return f"{domain_id}/{name.lstrip('/')}/{ros_type.dds_name}/{'*' if any_hash else ros_type.type_hash}"


def new_gid() -> bytes:
    """A fresh publisher GID (16 random bytes)."""
    return secrets.token_bytes(GID_BYTES)


@dataclass(frozen=True, slots=True)
class Attachment:
    """What rmw_zenoh attaches to a sample: sequence number, source time (ns since 1970), GID."""

    sequence: int
    source_time_ns: int
    gid: bytes

    def encode(self) -> bytes:
        """The 33 attachment bytes."""
        return _ATTACHMENT.pack(self.sequence, self.source_time_ns, GID_BYTES, self.gid)

    @staticmethod
    def decode(data: bytes) -> Attachment:
        """The attachment of a received sample.

        Raises:
            DecodeError: not rmw_zenoh's 33-byte attachment.
        """
        if len(data) != ATTACHMENT_BYTES or data[16] != GID_BYTES:
            raise DecodeError(
                f"rmw_zenoh attachment of {len(data)} bytes (GID length byte "
                f"{data[16] if len(data) > 16 else 'missing'}); expected {ATTACHMENT_BYTES} bytes with "
                f"a GID of {GID_BYTES} ({RMW_ZENOH_RELEASE} or later)"
            )
        sequence, stamp, _, gid = _ATTACHMENT.unpack(data)
        return Attachment(sequence, stamp, gid)


class AttachmentCounter:
    """One publisher's attachments: its GID and its sequence numbers (from 1)."""

    __slots__ = ("_gid", "sequence")

    def __init__(self, gid: bytes | None = None) -> None:
        self._gid = gid or new_gid()
        self.sequence = 0

    def next(self, source_time_ns: int) -> bytes:
        """The attachment of the next sample."""
        self.sequence += 1
        return _ATTACHMENT.pack(self.sequence, source_time_ns, GID_BYTES, self._gid)
