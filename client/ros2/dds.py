"""A DDS participant as rmw_cyclonedds_cpp makes one: its domain, its discovery range, the QoS of
each topic and the type hash in every endpoint's user data.

Discovery follows ROS 2's environment as rmw_cyclonedds_cpp reads it (``check_create_domain``):
``ROS_AUTOMATIC_DISCOVERY_RANGE`` LOCALHOST (no multicast, localhost as the one peer,
participant index auto up to 32), SUBNET (multicast, plus ``ROS_STATIC_PEERS``) or OFF, and then
``CYCLONEDDS_URI`` on top. Unlike ROS 2 (whose default is SUBNET) pdq-ros2 defaults to LOCALHOST:
nothing of ours reaches beyond loopback unless asked (``--discovery subnet``).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from enum import Enum

from cyclonedds.core import Listener
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic as DdsTopic
from cyclonedds.util import duration

from pdqik.proto.ros2.names import QosProfile, Topic

#: rmw_cyclonedds_cpp's MaxAutoParticipantIndex for LOCALHOST and SUBNET discovery.
MAX_AUTO_PARTICIPANT_INDEX = 32
#: A reliable writer blocks at most this long when its readers' history is full (rclcpp's 100 ms
#: default would stall the bridge; the bridge writes reliable topics from its own thread anyway).
RELIABLE_MAX_BLOCKING_MS = 10


class Discovery(Enum):
    """ROS_AUTOMATIC_DISCOVERY_RANGE's values."""

    LOCALHOST = "localhost"
    SUBNET = "subnet"
    OFF = "off"


def discovery_from_environment(environ: Mapping[str, str] | None = None) -> Discovery:
    """The range ROS 2's environment asks for; LOCALHOST when unset (ROS_LOCALHOST_ONLY=1 too)."""
    env = os.environ if environ is None else environ
    if env.get("ROS_LOCALHOST_ONLY", "") == "1":
        return Discovery.LOCALHOST
    text = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip().upper()
    return {"SUBNET": Discovery.SUBNET, "OFF": Discovery.OFF}.get(text, Discovery.LOCALHOST)


def domain_config(discovery: Discovery, static_peers: tuple[str, ...] = (), pid: int | None = None) -> str:
    """The Cyclone DDS configuration rmw_cyclonedds_cpp builds for ``discovery`` (before CYCLONEDDS_URI)."""
    parts = ["<CycloneDDS><Domain>"]
    if discovery != Discovery.SUBNET:
        parts.append("<General><AllowMulticast>false</AllowMulticast></General>")
    if discovery == Discovery.OFF:
        parts.append(
            "<Discovery><ParticipantIndex>none</ParticipantIndex>"
            f"<Tag>ros_discovery_off_{pid or os.getpid()}</Tag>"
        )
    else:
        parts.append(
            "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
            f"<MaxAutoParticipantIndex>{MAX_AUTO_PARTICIPANT_INDEX}</MaxAutoParticipantIndex>"
        )
        peers = (("localhost",) if discovery == Discovery.LOCALHOST else ()) + static_peers
        if peers:
            parts.append("<Peers>" + "".join(f'<Peer address="{p}"/>' for p in peers) + "</Peers>")
    parts.append("</Discovery></Domain></CycloneDDS>")
    return "".join(parts)


def open_participant(domain_id: int, discovery: Discovery) -> tuple[Domain, DomainParticipant]:
    """The domain (configured as rmw_cyclonedds_cpp would, CYCLONEDDS_URI last) and a participant."""
    peers = tuple(p for p in os.environ.get("ROS_STATIC_PEERS", "").split(";") if p.strip())
    config = domain_config(discovery, peers if discovery == Discovery.SUBNET else ())
    extra = os.environ.get("CYCLONEDDS_URI", "")
    domain = Domain(domain_id, f"{config},{extra}" if extra else config)
    return domain, DomainParticipant(domain_id)


def qos_of(profile: QosProfile, type_hash: str) -> Qos:
    """The DDS QoS of a ROS 2 profile, with ROS 2's ``typehash=...;`` user data."""
    reliability = (
        Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=RELIABLE_MAX_BLOCKING_MS))
        if profile.reliable
        else Policy.Reliability.BestEffort
    )
    return Qos(
        reliability,
        Policy.History.KeepLast(profile.depth),
        Policy.Durability.Volatile,
        Policy.DataRepresentation(use_cdrv0_representation=True),
        Policy.Userdata(f"typehash={type_hash};".encode("ascii")),
    )


def writer(participant: DomainParticipant, topic: Topic, data_type: type) -> DataWriter:
    """A writer of ``topic`` under its DDS name, type and QoS."""
    qos = qos_of(topic.qos, topic.type.type_hash)
    return DataWriter(participant, DdsTopic(participant, topic.dds_name, data_type), qos=qos)


def reader(participant: DomainParticipant, topic: Topic, data_type: type, listener: Listener) -> DataReader:
    """A reader of ``topic`` whose ``listener`` hears of every sample."""
    qos = qos_of(topic.qos, topic.type.type_hash)
    return DataReader(
        participant, DdsTopic(participant, topic.dds_name, data_type), qos=qos, listener=listener
    )
