"""The ROS 2 side of our values, in REP 103 units (metres, radians, right-handed frames).

Our wire speaks millimetres and (w, x, y, z) quaternions; ROS speaks metres and (x, y, z, w).
Everything crossing the boundary goes through this module: a received PoseStamped becomes a
``Pose`` (``pose_from_ros``), an answer becomes the doubles of the streamed messages
(``RobotState``). The section frames on /tf are the PCC transforms of the model (Rz(phi) Ry(theta)
Rz(-phi), the arc's chord as translation), each relative to the previous section's frame.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum

from pdqik.proto.errors import InvalidTargetError
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus

#: Metres per millimetre (REP 103: lengths in metres at the ROS boundary).
M_PER_MM = 1e-3
MM_PER_M = 1e3
_NS_PER_S = 1_000_000_000
#: |x| below this: sinc from its series (the straight section needs no special case).
_SINC_SERIES_BOUND = 1e-2


@dataclass(frozen=True, slots=True)
class RosTime:
    """builtin_interfaces/msg/Time: seconds and nanoseconds since 1970 UTC (ROS time, wall clock)."""

    sec: int
    nanosec: int

    @staticmethod
    def from_ns(ns: int) -> RosTime:
        """The time of ``ns`` nanoseconds since the epoch."""
        sec, nanosec = divmod(ns, _NS_PER_S)
        return RosTime(sec, nanosec)

    @staticmethod
    def now() -> RosTime:
        """The wall clock now (what rclcpp's Clock gives with ROS time off)."""
        return RosTime.from_ns(time.time_ns())

    def to_ns(self) -> int:
        """Nanoseconds since the epoch."""
        return self.sec * _NS_PER_S + self.nanosec

    @property
    def is_zero(self) -> bool:
        """True for the unset stamp (0, 0)."""
        return self.sec == 0 and self.nanosec == 0


@dataclass(frozen=True, slots=True)
class PoseStampedValue:
    """A geometry_msgs/msg/PoseStamped: metres and a (x, y, z, w) quaternion."""

    stamp: RosTime
    frame_id: str
    position_m: tuple[float, ...]
    orientation_xyzw: tuple[float, ...]


class DiagnosticLevel(IntEnum):
    """diagnostic_msgs/msg/DiagnosticStatus levels (a byte on the wire)."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


@dataclass(frozen=True, slots=True)
class DiagnosticStatusValue:
    """A diagnostic_msgs/msg/DiagnosticStatus; ``values`` are its KeyValue pairs."""

    level: DiagnosticLevel
    name: str
    message: str
    hardware_id: str
    values: tuple[tuple[str, str], ...] = ()


#: Answer statuses that are a warning (the robot moves, or holds, as asked); the others but OK
#: are errors (the target is not reached and will not be by waiting).
_WARN = frozenset({WireStatus.LIMITED, WireStatus.SEARCHING, WireStatus.DEADLINE_MISSED})


def diagnostic_level(status: WireStatus) -> DiagnosticLevel:
    """The diagnostic level of an answer's or a server's status (STALE for a stale robot)."""
    if status == WireStatus.OK:
        return DiagnosticLevel.OK
    if status == WireStatus.STALE:
        return DiagnosticLevel.STALE
    return DiagnosticLevel.WARN if status in _WARN else DiagnosticLevel.ERROR


def pose_from_ros(value: PoseStampedValue) -> Pose:
    """The Pose (mm, (w, x, y, z)) of a received PoseStamped (m, (x, y, z, w)).

    Raises:
        InvalidTargetError: a value is not finite (the quaternion's norm is checked where every
            target's is, by the target's encoder).
    """
    x, y, z = value.position_m
    qx, qy, qz, qw = value.orientation_xyzw
    pose = Pose((x * MM_PER_M, y * MM_PER_M, z * MM_PER_M), (qw, qx, qy, qz))
    if not pose.is_finite():
        raise InvalidTargetError(
            f"PoseStamped position {value.position_m} m, orientation {value.orientation_xyzw} "
            "(x, y, z, w) has a value that is not a finite number; send finite numbers"
        )
    return pose


def _sinc(x: float) -> float:
    if abs(x) < _SINC_SERIES_BOUND:
        x2 = x * x
        return 1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0))
    return math.sin(x) / x


def section_transform_m(theta: float, phi: float, length_mm: float) -> tuple[float, ...]:
    """One section's tip in its base frame: translation (x, y, z) m and rotation (x, y, z, w).

    The rotation is theta about (-sin phi, cos phi, 0) (Rz(phi) Ry(theta) Rz(-phi)); the
    translation is L (cos phi (theta/2) sinc^2(theta/2), sin phi (theta/2) sinc^2(theta/2),
    sinc theta), as in server/core/kinematics.py.
    """
    half = 0.5 * theta
    bend = half * _sinc(half) ** 2
    length_m = length_mm * M_PER_MM
    cp, sp, s = math.cos(phi), math.sin(phi), math.sin(half)
    return (
        length_m * cp * bend,
        length_m * sp * bend,
        length_m * _sinc(theta),
        -sp * s,
        cp * s,
        0.0,
        math.cos(half),
    )


@dataclass(frozen=True, slots=True)
class RobotState:
    """What one answer says of the robot, in our units: the doubles of its ROS messages.

    Attributes:
        theta_rad: Bending angle per section, base to tip, rad.
        phi_rad: Bending-plane angle per section, rad.
        cables_mm: Per section, per cable, mm (positive = pulled).
        tip_mm: Tip position, mm, base frame.
        tip_wxyz: Tip orientation (w, x, y, z).
    """

    theta_rad: tuple[float, ...]
    phi_rad: tuple[float, ...]
    cables_mm: tuple[tuple[float, ...], ...]
    tip_mm: tuple[float, ...]
    tip_wxyz: tuple[float, ...]

    def joint_positions(self) -> tuple[float, ...]:
        """theta_1, phi_1, theta_2, ... rad (the joint_states order)."""
        return tuple(v for pair in zip(self.theta_rad, self.phi_rad, strict=True) for v in pair)

    def cable_positions_m(self) -> tuple[float, ...]:
        """Every cable's displacement, section by section, m (positive = pulled)."""
        return tuple(v * M_PER_MM for row in self.cables_mm for v in row)

    def tip_doubles(self) -> tuple[float, ...]:
        """The tip PoseStamped's doubles: position m, orientation (x, y, z, w)."""
        w, x, y, z = self.tip_wxyz
        px, py, pz = self.tip_mm
        return (px * M_PER_MM, py * M_PER_MM, pz * M_PER_MM, x, y, z, w)

    def tf_doubles(self, lengths_mm: Sequence[float]) -> tuple[float, ...]:
        """Every section frame's transform from the previous one (translation m, rotation xyzw)."""
        out: list[float] = []
        for theta, phi, length in zip(self.theta_rad, self.phi_rad, lengths_mm, strict=True):
            out.extend(section_transform_m(theta, phi, length))
        return tuple(out)
