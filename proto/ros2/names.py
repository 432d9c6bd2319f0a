"""Names of one robot's ROS 2 face: topics, their types and QoS, frame ids and joint names.

Both faces use the same names. Per robot, under its namespace ``<ns>`` (default ``/pdq/<robot>``)::

    <ns>/target        geometry_msgs/msg/PoseStamped     in   the tip target (m, base frame)
    <ns>/joint_states  sensor_msgs/msg/JointState        out  theta and phi per section (rad)
    <ns>/cable_states  sensor_msgs/msg/JointState        out  one displacement per cable (m)
    <ns>/tip_pose      geometry_msgs/msg/PoseStamped     out  the tip the configuration sent reaches (m)
    /diagnostics       diagnostic_msgs/msg/DiagnosticArray  out  the server's state and counters
    /tf                tf2_msgs/msg/TFMessage            out  base -> section1 -> ... -> sectionN

On DDS a topic ``/a/b`` is ``rt/a/b`` and a type ``pkg/msg/T`` is ``pkg::msg::dds_::T_`` (what
rmw_cyclonedds_cpp names them); rmw_zenoh's key expressions are in rmw_zenoh.py. The type hashes
are REP 2016's RIHS01 of ROS 2 Jazzy's definitions (the same in Kilted and Rolling); a test
recomputes them with rosbags.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from enum import Enum

from pdqik.proto.errors import ProtocolError


class RosNameError(ProtocolError):
    """A namespace, topic or frame prefix that is not a valid ROS 2 name, or a bad domain id."""


#: Highest ROS_DOMAIN_ID (rmw's limit with the default DDS port mapping).
MAX_DOMAIN_ID = 232


def check_domain(value: int) -> int:
    """``value`` when it is a usable ROS domain id.

    Raises:
        RosNameError: outside 0..232.
    """
    if not 0 <= value <= MAX_DOMAIN_ID:
        raise RosNameError(f"ROS domain id {value}, allowed 0..{MAX_DOMAIN_ID}")
    return value


def domain_from_environment(default: int = 0) -> int:
    """ROS_DOMAIN_ID from the environment (ROS 2's rule: unset or empty is ``default``).

    Raises:
        RosNameError: not an integer in 0..232.
    """
    text = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not text:
        return default
    try:
        value = int(text)
    except ValueError:
        raise RosNameError(f"ROS_DOMAIN_ID={text!r} is not an integer; allowed 0..{MAX_DOMAIN_ID}") from None
    return check_domain(value)


@dataclass(frozen=True, slots=True)
class RosType:
    """A ROS 2 message type: its name, its DDS name and its RIHS01 type hash."""

    name: str
    type_hash: str

    @property
    def dds_name(self) -> str:
        """``pkg::msg::dds_::Type_``, as rmw_cyclonedds_cpp and rmw_zenoh name it."""
        package, kind, leaf = self.name.split("/")
        return f"{package}::{kind}::dds_::{leaf}_"


POSE_STAMPED = RosType(
    "geometry_msgs/msg/PoseStamped", "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8"
)
JOINT_STATE = RosType(
    "sensor_msgs/msg/JointState", "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
)
TF_MESSAGE = RosType(
    "tf2_msgs/msg/TFMessage", "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
)
DIAGNOSTIC_ARRAY = RosType(
    "diagnostic_msgs/msg/DiagnosticArray",
    "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e",
)


@dataclass(frozen=True, slots=True)
class QosProfile:
    """The ROS 2 QoS profile of a topic (history is KEEP_LAST with ``depth``, durability VOLATILE).

    Attributes:
        name: rclcpp's name for the profile.
        reliable: RELIABLE (else BEST_EFFORT).
        depth: KEEP_LAST depth.
    """

    name: str
    reliable: bool
    depth: int


#: rclcpp::SensorDataQoS: best effort, keep last 5 (the stream: a late sample is worth nothing).
SENSOR_DATA = QosProfile("sensor_data", reliable=False, depth=5)
#: rclcpp's default (rmw_qos_profile_default): reliable, keep last 10 (the status).
RELIABLE = QosProfile("default", reliable=True, depth=10)
#: tf2_ros::DynamicBroadcasterQoS: reliable, keep last 100 (what tf2 listeners ask for).
TF_QOS = QosProfile("tf2_dynamic", reliable=True, depth=100)


class Direction(Enum):
    """Whether the face subscribes to a topic or publishes it."""

    IN = "in"
    OUT = "out"


@dataclass(frozen=True, slots=True)
class Topic:
    """One topic of the face: its fully qualified name, type, QoS, direction and units."""

    name: str
    type: RosType
    qos: QosProfile
    direction: Direction
    units: str

    @property
    def dds_name(self) -> str:
        """The DDS topic name: ``rt`` + the ROS name (rmw_cyclonedds_cpp's mapping)."""
        return "rt" + self.name


_TOKEN = r"[A-Za-z_][A-Za-z0-9_]*"
_NAMESPACE_RE = re.compile(rf"(?:/{_TOKEN})+")
_FRAME_PREFIX_RE = re.compile(r"[A-Za-z0-9_]*")


def ros_token(text: str) -> str:
    """``text`` as one ROS name token: other characters become '_', a leading digit gets '_'."""
    token = re.sub(r"[^A-Za-z0-9_]", "_", text)
    return token if token and not token[0].isdigit() else f"_{token}"


@dataclass(frozen=True, slots=True)
class RosNaming:
    """The names of one robot's face.

    Attributes:
        robot_id: Our robot id (the DiagnosticStatus hardware_id).
        namespace: ROS namespace of the robot's topics, e.g. ``/pdq/paper3``.
        frame_prefix: Prefix of the frame ids and joint names, e.g. ``paper3_``.
        diagnostics_topic: Where the status goes (the diagnostic aggregator's ``/diagnostics``).
        tf_topic: Where the section frames go.
    """

    robot_id: str
    namespace: str
    frame_prefix: str
    diagnostics_topic: str = "/diagnostics"
    tf_topic: str = "/tf"

    def __post_init__(self) -> None:
        for what, name in (
            ("namespace", self.namespace),
            ("diagnostics topic", self.diagnostics_topic),
            ("tf topic", self.tf_topic),
        ):
            if not _NAMESPACE_RE.fullmatch(name):
                raise RosNameError(
                    f"ROS {what} {name!r} is not a fully qualified ROS 2 name: use '/' followed by "
                    "tokens of letters, digits and '_' (not starting with a digit), e.g. '/pdq/paper3'"
                )
        if not _FRAME_PREFIX_RE.fullmatch(self.frame_prefix):
            raise RosNameError(f"frame prefix {self.frame_prefix!r} may hold only letters, digits and '_'")

    @staticmethod
    def default(robot_id: str, namespace: str | None = None, frame_prefix: str | None = None) -> RosNaming:
        """The names of ``robot_id`` (namespace ``/pdq/<robot>``, prefix ``<robot>_`` unless given)."""
        token = ros_token(robot_id)
        return RosNaming(
            robot_id,
            namespace if namespace is not None else f"/pdq/{token}",
            frame_prefix if frame_prefix is not None else f"{token}_",
        )

    @property
    def base_frame(self) -> str:
        """The robot's base frame: targets and the tip pose are in it."""
        return f"{self.frame_prefix}base"

    def section_frame(self, index: int) -> str:
        """The frame at the tip of section ``index`` (1 = at the base)."""
        return f"{self.frame_prefix}section{index}"

    def joint_names(self, sections: int) -> tuple[str, ...]:
        """``<prefix>section<i>_theta``, ``..._phi`` per section, base to tip."""
        return tuple(f"{self.section_frame(i)}_{a}" for i in range(1, sections + 1) for a in ("theta", "phi"))

    def cable_names(self, cable_counts: tuple[int, ...]) -> tuple[str, ...]:
        """``<prefix>section<i>_cable<j>`` (j from 0, as on our wire), section by section."""
        return tuple(
            f"{self.section_frame(i)}_cable{j}"
            for i, count in enumerate(cable_counts, 1)
            for j in range(count)
        )

    def tf_frames(self, sections: int) -> tuple[tuple[str, str], ...]:
        """(parent, child) of every section frame: base -> section1 -> ... -> sectionN."""
        parents = (self.base_frame, *(self.section_frame(i) for i in range(1, sections)))
        return tuple((p, self.section_frame(i)) for i, p in enumerate(parents, 1))

    # -- the topics ------------------------------------------------------------------------------
    @property
    def target(self) -> Topic:
        """The tip target the face subscribes to."""
        return Topic(f"{self.namespace}/target", POSE_STAMPED, SENSOR_DATA, Direction.IN, "m, base frame")

    @property
    def joint_states(self) -> Topic:
        """theta and phi per section."""
        return Topic(f"{self.namespace}/joint_states", JOINT_STATE, SENSOR_DATA, Direction.OUT, "rad")

    @property
    def cable_states(self) -> Topic:
        """The cable displacements, one joint per cable."""
        return Topic(
            f"{self.namespace}/cable_states", JOINT_STATE, SENSOR_DATA, Direction.OUT, "m, positive = pulled"
        )

    @property
    def tip_pose(self) -> Topic:
        """The tip the configuration sent reaches."""
        return Topic(f"{self.namespace}/tip_pose", POSE_STAMPED, SENSOR_DATA, Direction.OUT, "m, base frame")

    @property
    def diagnostics(self) -> Topic:
        """The server's state, counters and the last answer's status."""
        return Topic(self.diagnostics_topic, DIAGNOSTIC_ARRAY, RELIABLE, Direction.OUT, "counts, us")

    @property
    def tf(self) -> Topic:
        """The section frames."""
        return Topic(self.tf_topic, TF_MESSAGE, TF_QOS, Direction.OUT, "m, rad (quaternion)")

    def topics(self) -> tuple[Topic, ...]:
        """Every topic of the face, the target first."""
        return (self.target, self.joint_states, self.cable_states, self.tip_pose, self.diagnostics, self.tf)
