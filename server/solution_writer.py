"""Serializes the Solution of one solve into bytes, reusing one protobuf message per robot.

Building a fresh ``pb.Solution`` with its nested sections cost about 19 us per target
on the development machine; overwriting the fields of a message kept for the robot
costs less than half of that. (A hand-written encoder, a struct of every double with
its tag, measured no faster than this within the noise: the Python work is in
gathering the values, not in the encoding.) The bytes are the same Solution message as
codec.encode_solution writes.
"""

from __future__ import annotations

from collections.abc import Sequence

from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.codec import DecodedTarget
from pdqik.proto.status import WireStatus
from pdqik.proto.version import PROTOCOL_VERSION

from .cable_map import CableMap
from .robot import RobotModel
from .solver import IkResult, SolveStatus

#: The wire status of each solver outcome.
SOLVE_TO_WIRE = {
    SolveStatus.OK: WireStatus.OK,
    SolveStatus.AT_BOUND: WireStatus.AT_BOUND,
    SolveStatus.UNREACHABLE: WireStatus.UNREACHABLE,
    SolveStatus.NOT_CONVERGED: WireStatus.NOT_CONVERGED,
}


def solve_message(result: IkResult, beyond_reach_mm: float) -> str:
    """What the client should know about a solve that is not plainly OK ("" when it is).

    Args:
        result: The solve.
        beyond_reach_mm: How far the target lies outside the sphere of radius L
            around the base, mm (<= 0 when inside).
    """
    err, ori = result.position_error_mm, result.orientation_error_rad
    if beyond_reach_mm > 0.0:
        return (f"target is {beyond_reach_mm:.3f} mm beyond the robot's reach (farther from the "
                f"base than its length); best effort is {err:.3f} mm and {ori:.4f} rad away")
    if result.status == SolveStatus.OK:
        return ""
    if result.status == SolveStatus.AT_BOUND:
        return (f"a bending limit holds the tip {err:.3f} mm and {ori:.4f} rad from the target "
                f"(best effort within the limits)")
    if result.status == SolveStatus.UNREACHABLE:
        return (f"target unreachable: the closest configuration within the limits is {err:.3f} mm "
                f"and {ori:.4f} rad from it")
    return (f"solver stopped after {result.iterations} iterations, {err:.3f} mm and {ori:.4f} rad "
            f"from the target; raise max_iterations or send nearer targets")


class SolutionWriter:
    """Holds one reusable Solution message for a robot and fills it per answer
    (single-threaded use only).

    Args:
        robot: The robot (its id, section count and tendon layout).
    """

    def __init__(self, robot: RobotModel) -> None:
        self._cables = CableMap(robot)
        self._n = robot.n_sections
        self._msg = pb.Solution(protocol_version=PROTOCOL_VERSION, robot_id=robot.robot_id)
        for section in robot.sections:
            state = self._msg.sections.add()
            state.cable_displacement_mm.extend([0.0] * section.tendons.count)
        self._sections = list(self._msg.sections)
        self._cable_fields = [s.cable_displacement_mm for s in self._sections]

    def write(
        self,
        target: DecodedTarget,
        result: IkResult,
        *,
        status: WireStatus,
        solve_status: WireStatus | None = None,
        server_receive_time_ns: int,
        server_send_time_ns: int,
        solve_time_us: float,
        deadline_us: float,
        superseded: Sequence[int] = (),
        message: str = "",
    ) -> bytes:
        """Returns the serialized Solution answering ``target`` with ``result``.

        Args:
            target: The target answered (its sequence and client time are echoed).
            result: The solve (configuration, achieved pose, errors).
            status: What the client should make of the answer.
            solve_status: The solve's outcome; None = the solver's status.
            server_receive_time_ns: When the target was taken in, monotonic ns.
            server_send_time_ns: The send stamp, monotonic ns.
            solve_time_us: Solver wall time, us.
            deadline_us: The time budget of this target, us.
            superseded: Sequences of the older targets skipped for this one.
            message: Detail for a status that is not OK.
        """
        m = self._msg
        m.sequence = target.sequence
        m.client_send_time_ns = target.client_send_time_ns
        m.server_receive_time_ns = server_receive_time_ns
        m.server_send_time_ns = server_send_time_ns
        m.status = status
        m.solve_status = SOLVE_TO_WIRE[result.status] if solve_status is None else solve_status
        values = result.values
        cables = self._cables.displacements_mm(values)
        for i in range(self._n):
            section = self._sections[i]
            section.theta_rad = values[2 * i]
            section.phi_rad = values[2 * i + 1]
            self._cable_fields[i][:] = cables[i]
        m.x_mm, m.y_mm, m.z_mm = result.tip_position_mm
        m.qw, m.qx, m.qy, m.qz = result.tip_orientation_wxyz
        m.position_error_mm = result.position_error_mm
        m.orientation_error_rad = result.orientation_error_rad
        m.iterations = result.iterations
        m.solve_time_us = solve_time_us
        m.deadline_us = deadline_us
        if superseded or m.superseded_sequences:
            m.superseded_sequences[:] = superseded
        m.message = message
        return m.SerializeToString()
