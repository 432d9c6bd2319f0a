"""What the client receives: typed views of the server's Solution and RobotInfo messages."""

from __future__ import annotations

from dataclasses import dataclass

from pdqik.client.timing import RoundTrip
from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.status import WireStatus, wire_status


@dataclass(frozen=True, slots=True)
class Solution:
    """The server's answer to one target.

    Attributes:
        sequence: The target's sequence number (echoed).
        status: What to make of the answer (OK, DEADLINE_MISSED, NOT_CONVERGED, ...).
        solve_status: The solver's own outcome.
        theta_rad: Bending angle per section, base to tip, rad.
        phi_rad: Bending-plane angle per section, rad.
        cable_displacement_mm: Per section, per cable, mm (positive = pulled).
        tip_position_mm: The tip position the configuration reaches, mm.
        tip_orientation_wxyz: Its orientation, unit quaternion.
        position_error_mm: Distance from the reached to the commanded tip position, mm.
        orientation_error_rad: Rotation angle between reached and commanded orientation, rad.
        iterations: Solver iterations.
        solve_time_us: Solver wall time, us.
        superseded_sequences: Older targets the server skipped in favour of this one.
        message: Human-readable detail when status is not OK.
        round_trip: The four time stamps, when this client sent the target (else None).
        client_id: Whose target this answers (echoed).
        target_age_us: The target's age (from its send, on the client's clock plus the
            server's floor estimate) when the server took it up, us.
        client_send_ns: The target's send time, this client's monotonic clock, ns: the age of
            the answer's target is ``time.monotonic_ns() - client_send_ns``.
        max_age_ms: The maximum age the server applied to the target, ms (0: none).
        bending_margin_rad: Least distance of a section's bending angle from its limit in the
            configuration sent, rad (0: at a limit).
        reach_margin_mm: The robot's length minus the distance of the tip sent from the base, mm.
    """

    sequence: int
    status: WireStatus
    solve_status: WireStatus
    theta_rad: tuple[float, ...]
    phi_rad: tuple[float, ...]
    cable_displacement_mm: tuple[tuple[float, ...], ...]
    tip_position_mm: tuple[float, float, float]
    tip_orientation_wxyz: tuple[float, float, float, float]
    position_error_mm: float
    orientation_error_rad: float
    iterations: int
    solve_time_us: float
    superseded_sequences: tuple[int, ...]
    message: str
    round_trip: RoundTrip | None
    client_id: str = ""
    target_age_us: float = 0.0
    client_send_ns: int = 0
    max_age_ms: float = 0.0
    bending_margin_rad: float = 0.0
    reach_margin_mm: float = 0.0

    @staticmethod
    def from_message(msg: pb.Solution, client_receive_ns: int | None = None) -> Solution:
        """Builds the view of a decoded Solution; client_receive_ns (client clock) adds the round trip."""
        trip = None
        if client_receive_ns is not None:
            trip = RoundTrip(
                msg.sequence,
                msg.client_send_time_ns,
                msg.server_receive_time_ns,
                msg.server_send_time_ns,
                client_receive_ns,
            )
        sections = msg.sections
        return Solution(
            sequence=msg.sequence,
            status=wire_status(msg.status),
            solve_status=wire_status(msg.solve_status),
            theta_rad=tuple(s.theta_rad for s in sections),
            phi_rad=tuple(s.phi_rad for s in sections),
            cable_displacement_mm=tuple(tuple(s.cable_displacement_mm) for s in sections),
            tip_position_mm=(msg.x_mm, msg.y_mm, msg.z_mm),
            tip_orientation_wxyz=(msg.qw, msg.qx, msg.qy, msg.qz),
            position_error_mm=msg.position_error_mm,
            orientation_error_rad=msg.orientation_error_rad,
            iterations=msg.iterations,
            solve_time_us=msg.solve_time_us,
            superseded_sequences=tuple(msg.superseded_sequences),
            message=msg.message,
            round_trip=trip,
            client_id=msg.client_id,
            target_age_us=msg.target_age_us,
            client_send_ns=msg.client_send_time_ns,
            max_age_ms=msg.max_age_ms,
            bending_margin_rad=msg.bending_margin_rad,
            reach_margin_mm=msg.reach_margin_mm,
        )


@dataclass(frozen=True, slots=True)
class SectionDescription:
    """One section as the server describes it (lengths mm, angles rad)."""

    length_mm: float
    max_bending_rad: float
    cable_count: int
    cable_radius_mm: float
    cable_offset_rad: float


@dataclass(frozen=True, slots=True)
class RobotDescription:
    """The robot a server serves (from its `info` queryable): geometry, the server that serves it,
    its motion limits (mm/s, rad/s), the caps (payload bytes, clients, deadline us, a client's
    idle time s, a target's default maximum age ms) and what an OK answer guarantees (tip errors
    mm, rad); contract_revision 0 is a server older than revision 3."""

    robot_id: str
    name: str
    protocol_version: int
    total_length_mm: float
    key_prefix: str
    sections: tuple[SectionDescription, ...]
    server_id: str = ""
    max_cable_speed_mm_s: float = 0.0
    max_bending_speed_rad_s: float = 0.0
    max_target_payload_bytes: int = 0
    max_clients: int = 0
    deadline_us: float = 0.0
    client_idle_s: float = 0.0
    stale_after_ms: float = 0.0
    contract_revision: int = 0
    max_target_age_ms: float = 0.0
    ok_position_tolerance_mm: float = 0.0
    ok_orientation_tolerance_rad: float = 0.0

    @staticmethod
    def from_message(msg: pb.RobotInfo) -> RobotDescription:
        """Builds the view of a decoded RobotInfo."""
        return RobotDescription(
            robot_id=msg.robot_id,
            name=msg.name,
            protocol_version=msg.protocol_version,
            total_length_mm=msg.total_length_mm,
            key_prefix=msg.key_prefix,
            sections=tuple(
                SectionDescription(
                    s.length_mm, s.max_bending_rad, s.cable_count, s.cable_radius_mm, s.cable_offset_rad
                )
                for s in msg.sections
            ),
            server_id=msg.server_id,
            max_cable_speed_mm_s=msg.max_cable_speed_mm_s,
            max_bending_speed_rad_s=msg.max_bending_speed_rad_s,
            max_target_payload_bytes=msg.max_target_payload_bytes,
            max_clients=msg.max_clients,
            deadline_us=msg.deadline_us,
            client_idle_s=msg.client_idle_s,
            stale_after_ms=msg.stale_after_ms,
            contract_revision=msg.contract_revision,
            max_target_age_ms=msg.max_target_age_ms,
            ok_position_tolerance_mm=msg.ok_position_tolerance_mm,
            ok_orientation_tolerance_rad=msg.ok_orientation_tolerance_rad,
        )
