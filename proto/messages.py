"""Encoding and decoding of the server-to-client messages.

Solution, ServerStatus and RobotInfo are built from plain Python values (objects
with the wire field names as attributes, see values.py) and decoded into the
generated message classes, which are the natural read API for clients. The names
are re-exported by codec.py, the one import a caller needs.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any, cast

from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.parsing import decode_checked
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.proto.version import PROTOCOL_VERSION

if TYPE_CHECKING:  # codec imports this module; import it for annotations only
    from pdqik.proto.codec import DecodedTarget

_POSE_FIELDS = ("x_mm", "y_mm", "z_mm", "qw", "qx", "qy", "qz")


def _pose_fields(pose: Pose) -> dict[str, float]:
    """Pose as the x_mm..qz keyword arguments shared by Solution and Target."""
    return dict(zip(_POSE_FIELDS, pose.as_tuple(), strict=True))


def _section_states(sections: Iterable[Any]) -> list[pb.SectionState]:
    """SectionState messages from objects with theta_rad, phi_rad, cable_displacement_mm."""
    return [
        pb.SectionState(
            theta_rad=s.theta_rad,
            phi_rad=s.phi_rad,
            cable_displacement_mm=[float(c) for c in s.cable_displacement_mm],
        )
        for s in sections
    ]


def encode_solution(
    target: DecodedTarget,
    *,
    server_receive_time_ns: int,
    status: WireStatus,
    solve_status: WireStatus,
    sections: Iterable[Any],
    achieved_pose: Pose,
    position_error_mm: float,
    orientation_error_rad: float,
    iterations: int,
    solve_time_us: float,
    deadline_us: float,
    superseded_sequences: Iterable[int] = (),
    message: str = "",
    server_send_time_ns: int | None = None,
    target_age_us: float = 0.0,
    max_age_ms: float = 0.0,
    bending_margin_rad: float = 0.0,
    reach_margin_mm: float = 0.0,
) -> bytes:
    """Serializes the Solution answering ``target`` (its ids and time are echoed).

    Args:
        target: The decoded target being answered.
        server_receive_time_ns: time.monotonic_ns() when the target arrived.
        status: What the client should make of the answer.
        solve_status: The solver's own outcome.
        sections: Per section, base to tip, objects with ``theta_rad``,
            ``phi_rad`` and ``cable_displacement_mm`` (e.g. SectionStateValues).
        achieved_pose: Forward kinematics of the solution (mm, unit quaternion).
        position_error_mm: Distance achieved-to-target in mm.
        orientation_error_rad: Rotation angle achieved-to-target in rad.
        iterations: Solver iterations used.
        solve_time_us: Solver wall time in µs.
        deadline_us: The server's budget from receipt to send, µs.
        superseded_sequences: Sequences of older targets skipped for this one.
        message: Human-readable detail when status is not OK.
        server_send_time_ns: Send stamp on the same clock; None stamps
            time.monotonic_ns() now, as late as possible before publishing.
        target_age_us: The target's estimated age when the server took it up, us.
        max_age_ms: The maximum age applied to the target, ms (0: none).
        bending_margin_rad: Least (bending limit - |theta|) over the sections sent, rad.
        reach_margin_mm: The robot's length minus the distance of the tip sent from the
            base, mm.

    Returns:
        The serialized Solution.
    """
    sent_ns = time.monotonic_ns() if server_send_time_ns is None else server_send_time_ns
    return pb.Solution(
        protocol_version=PROTOCOL_VERSION,
        robot_id=target.robot_id,
        sequence=target.sequence,
        client_send_time_ns=target.client_send_time_ns,
        server_receive_time_ns=server_receive_time_ns,
        server_send_time_ns=sent_ns,
        status=cast("pb.Status", int(status)),  # the wire enum is an int; the stub wants pb.Status
        solve_status=cast("pb.Status", int(solve_status)),
        sections=_section_states(sections),
        position_error_mm=position_error_mm,
        orientation_error_rad=orientation_error_rad,
        iterations=iterations,
        solve_time_us=solve_time_us,
        deadline_us=deadline_us,
        superseded_sequences=superseded_sequences,
        message=message,
        client_id=target.client_id,
        target_age_us=target_age_us,
        max_age_ms=max_age_ms,
        bending_margin_rad=bending_margin_rad,
        reach_margin_mm=reach_margin_mm,
        **_pose_fields(achieved_pose),
    ).SerializeToString()


def _percentiles(values: Any | None) -> pb.Percentiles | None:
    """Percentiles message from an object with p50_us..count, None stays unset."""
    if values is None:
        return None
    return pb.Percentiles(
        p50_us=values.p50_us,
        p99_us=values.p99_us,
        p999_us=values.p999_us,
        max_us=values.max_us,
        count=values.count,
    )


def encode_server_status(
    *,
    robot_id: str,
    server_time_ns: int,
    uptime_s: float,
    state: WireStatus,
    received: int = 0,
    answered: int = 0,
    superseded: int = 0,
    rejected: int = 0,
    missed: int = 0,
    receive_to_publish: Any | None = None,
    solve_time: Any | None = None,
    tick_lateness: Any | None = None,
    rate_hz: float = 0.0,
    last_sequence: int = 0,
    message: str = "",
    missed_gc: int = 0,
    missed_solver: int = 0,
    missed_scheduling: int = 0,
    queries: int = 0,
    ticks_skipped: int = 0,
    deadline_us: float = 0.0,
    stale_after_ms: float = 0.0,
    v2: Any | None = None,
) -> bytes:
    """Serializes a ServerStatus health report.

    Args:
        robot_id: The served robot.
        server_time_ns: time.monotonic_ns() at the report.
        uptime_s: Seconds since the server started.
        state: Overall health, e.g. WireStatus.OK or WireStatus.STALE.
        received: Targets received since start.
        answered: Solutions published since start.
        superseded: Targets skipped for a newer one since start.
        rejected: Targets answered with an ErrorReply since start.
        missed: Solves that missed their deadline since start.
        receive_to_publish: Receive-to-publish latency summary in µs (an object
            with p50_us, p99_us, p999_us, max_us, count, e.g. pdqik.common.statistics.Percentiles).
        solve_time: Solver time summary in µs, same shape.
        tick_lateness: Solver loop tick lateness summary in µs, same shape.
        rate_hz: Solutions per second over the reporting window.
        last_sequence: Sequence of the last answered target.
        message: Human-readable detail when state is not OK.
        missed_gc: Misses during which the garbage collector ran.
        missed_solver: Misses where the target was on time when its solve began.
        missed_scheduling: Misses where it was late before its solve, or preempted.
        queries: One-shot solve and info queries answered since start.
        ticks_skipped: Loop ticks skipped because the loop fell a period behind.
        deadline_us: The per-target time budget in µs.
        stale_after_ms: No target for this long makes the state STALE, ms.
        v2: The counters new in protocol 2 (an object with expired, too_large, busy,
            queries_busy, active_clients, server_id, out_of_order, server_start_unix_ns;
            e.g. StatusExtras);
            None leaves them 0.

    Returns:
        The serialized ServerStatus.
    """
    extras = {name: getattr(v2, name) for name in _STATUS_V2_FIELDS} if v2 is not None else {}
    return pb.ServerStatus(
        protocol_version=PROTOCOL_VERSION,
        robot_id=robot_id,
        server_time_ns=server_time_ns,
        uptime_s=uptime_s,
        state=cast("pb.Status", int(state)),  # the wire enum is an int; the stub wants pb.Status
        received=received,
        answered=answered,
        superseded=superseded,
        rejected=rejected,
        missed=missed,
        receive_to_publish=_percentiles(receive_to_publish),
        solve_time=_percentiles(solve_time),
        tick_lateness=_percentiles(tick_lateness),
        rate_hz=rate_hz,
        last_sequence=last_sequence,
        message=message,
        missed_gc=missed_gc,
        missed_solver=missed_solver,
        missed_scheduling=missed_scheduling,
        queries=queries,
        ticks_skipped=ticks_skipped,
        deadline_us=deadline_us,
        stale_after_ms=stale_after_ms,
        **extras,
    ).SerializeToString()


_STATUS_V2_FIELDS = (
    "expired",
    "too_large",
    "busy",
    "queries_busy",
    "active_clients",
    "server_id",
    "out_of_order",
    "server_start_unix_ns",
)
_INFO_V2_FIELDS = (
    "server_id",
    "server_host",
    "server_pid",
    "server_start_unix_ns",
    "max_cable_speed_mm_s",
    "max_bending_speed_rad_s",
    "max_target_payload_bytes",
    "max_string_chars",
    "max_clients",
    "client_idle_s",
    "deadline_us",
    "stale_after_ms",
    "contract_revision",
    "max_target_age_ms",
    "ok_position_tolerance_mm",
    "ok_orientation_tolerance_rad",
)


def encode_robot_info(
    *, robot_id: str, name: str, sections: Iterable[Any], key_prefix: str, serving: Any | None = None
) -> bytes:
    """Serializes RobotInfo; total_length_mm is the sum of the section lengths.

    Args:
        robot_id: The robot id.
        name: Human-readable robot name.
        sections: Base to tip, objects with ``length_mm``, ``max_bending_rad``,
            ``cable_count``, ``cable_radius_mm``, ``cable_offset_rad`` (e.g.
            SectionInfoValues or the robot model's own section class).
        key_prefix: The key prefix the server runs under, e.g. "pdq".
        serving: Who serves the robot, its motion limits and caps: an object with the
            RobotInfo fields new in protocol 2 (server_id ... ok_orientation_tolerance_rad,
            e.g. ServingInfo); None leaves them unset.

    Returns:
        The serialized RobotInfo.
    """
    extras = {name: getattr(serving, name) for name in _INFO_V2_FIELDS} if serving is not None else {}
    infos = [
        pb.SectionInfo(
            length_mm=s.length_mm,
            max_bending_rad=s.max_bending_rad,
            cable_count=s.cable_count,
            cable_radius_mm=s.cable_radius_mm,
            cable_offset_rad=s.cable_offset_rad,
        )
        for s in sections
    ]
    return pb.RobotInfo(
        protocol_version=PROTOCOL_VERSION,
        robot_id=robot_id,
        name=name,
        sections=infos,
        total_length_mm=sum(s.length_mm for s in infos),
        key_prefix=key_prefix,
        **extras,
    ).SerializeToString()


def decode_solution(data: bytes) -> pb.Solution:
    """Decodes a Solution. Raises DecodeError or UnsupportedVersionError."""
    return decode_checked(pb.Solution, data)


def decode_server_status(data: bytes) -> pb.ServerStatus:
    """Decodes a ServerStatus. Raises DecodeError or UnsupportedVersionError."""
    return decode_checked(pb.ServerStatus, data)


def decode_robot_info(data: bytes) -> pb.RobotInfo:
    """Decodes a RobotInfo. Raises DecodeError or UnsupportedVersionError."""
    return decode_checked(pb.RobotInfo, data)
