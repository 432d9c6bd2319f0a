"""Plain Python values that the codec encodes into the repeated/nested messages.

The encoders accept any object with the same attribute names (duck typing), so a
robot model's own section class works as long as it has these attributes; these
frozen dataclasses are for callers that have none.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True, slots=True)
class SectionStateValues:
    """Configuration of one section (wire message SectionState).

    Attributes:
        theta_rad: Bending angle in rad.
        phi_rad: Direction of the bending plane about Z in rad.
        cable_displacement_mm: Displacement of each cable in mm, SectionInfo order.
    """

    theta_rad: float
    phi_rad: float
    cable_displacement_mm: tuple[float, ...] = field(default_factory=tuple)


@dataclass(frozen=True, slots=True)
class SectionInfoValues:
    """Geometry of one section (wire message SectionInfo).

    Attributes:
        length_mm: Backbone length in mm.
        max_bending_rad: Limit of theta_rad in rad.
        cable_count: Number of cables driving the section.
        cable_radius_mm: Distance of the cables from the backbone in mm.
        cable_offset_rad: Angle of the first cable about Z in rad.
    """

    length_mm: float
    max_bending_rad: float
    cable_count: int
    cable_radius_mm: float
    cable_offset_rad: float = 0.0


@dataclass(frozen=True, slots=True)
class ServingInfo:
    """The RobotInfo fields new in protocol 2: who serves the robot, its motion limits, the caps.

    Attributes:
        server_id: "<host>:<pid>:<start unix ns>", unique per server process.
        server_host: Host name of the server process.
        server_pid: Its process id.
        server_start_unix_ns: Its start, wall clock, ns since 1970.
        max_cable_speed_mm_s: Fastest cable displacement rate the robot follows, mm/s.
        max_bending_speed_rad_s: Fastest bending rate, rad/s.
        max_target_payload_bytes: Largest Target payload accepted, bytes.
        max_string_chars: Largest robot_id and client_id, characters.
        max_clients: Clients served at once per robot.
        client_idle_s: A client that sent nothing this long is forgotten, s.
        deadline_us: The server's budget per answer, from receipt to send, us.
        stale_after_ms: No target for this long: state STALE, ms.
        contract_revision: The revision of the contract the server follows (version.py).
        max_target_age_ms: A Target's maximum age when it sets none, ms.
        ok_position_tolerance_mm: An OK answer's position error is at most this, mm.
        ok_orientation_tolerance_rad: An OK answer's orientation error is at most this, rad.
    """

    server_id: str
    server_host: str
    server_pid: int
    server_start_unix_ns: int
    max_cable_speed_mm_s: float
    max_bending_speed_rad_s: float
    max_target_payload_bytes: int
    max_string_chars: int
    max_clients: int
    client_idle_s: float
    deadline_us: float
    stale_after_ms: float
    contract_revision: int = 0
    max_target_age_ms: float = 0.0
    ok_position_tolerance_mm: float = 0.0
    ok_orientation_tolerance_rad: float = 0.0


@dataclass(frozen=True, slots=True)
class StatusExtras:
    """The ServerStatus fields new in protocol 2 (see pdqik.proto for each)."""

    expired: int = 0
    too_large: int = 0
    busy: int = 0
    queries_busy: int = 0
    active_clients: int = 0
    server_id: str = ""
    out_of_order: int = 0
    server_start_unix_ns: int = 0
