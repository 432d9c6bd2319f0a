"""What a solve's outcome means on the wire: its status, and the message a client reads.

The Solution itself is written by the compiled codec (compiled_wire.py).
"""

from __future__ import annotations

import math

from pdqik.proto.codec import DecodedTarget
from pdqik.proto.errors import InvalidTargetError
from pdqik.proto.status import WireStatus
from pdqik.server.core.robot import MotionLimits
from pdqik.server.core.solver import IkResult, SolveStatus
from pdqik.server.core.tracker import Motion

#: The wire status of each solver outcome.
SOLVE_TO_WIRE = {
    SolveStatus.OK: WireStatus.OK,
    SolveStatus.AT_BOUND: WireStatus.AT_BOUND,
    SolveStatus.UNREACHABLE: WireStatus.UNREACHABLE,
    SolveStatus.NOT_CONVERGED: WireStatus.NOT_CONVERGED,
}


_CODE_TO_WIRE = tuple(SOLVE_TO_WIRE.get(s, WireStatus.INTERNAL_ERROR) for s in SolveStatus)


def wire_status(code: int, motion: Motion) -> WireStatus:
    """The wire status of what was sent: LIMITED or SEARCHING while not at the solution, else the
    status of the configuration sent (OK only when it meets the tolerance)."""
    if motion == Motion.LIMITED:
        return WireStatus.LIMITED
    if motion == Motion.SEARCHING:
        return WireStatus.SEARCHING
    return _CODE_TO_WIRE[code]


def solve_wire_status(code: int) -> WireStatus:
    """The wire status of a solver outcome (SolveStatus value)."""
    return _CODE_TO_WIRE[code]


def motion_message(motion: Motion, result: IkResult, limits: MotionLimits) -> str:
    """What the client should know about a configuration held back from the solution."""
    err, ori = result.position_error_mm, result.orientation_error_rad
    if motion == Motion.SEARCHING:
        return (
            f"searching for a solution of a far target (it continues at the next answers); "
            f"the robot holds, {err:.3f} mm and {ori:.4f} rad from the target"
        )
    return (
        f"moving to the solution at the motion limits ({limits.max_cable_speed_mm_s:g} mm/s of "
        f"cable, {limits.max_bending_speed_rad_s:g} rad/s of bending): {err:.3f} mm and "
        f"{ori:.4f} rad from the target"
    )


def solve_message(result: IkResult, beyond_reach_mm: float) -> str:
    """What the client should know about a solve that is not plainly OK ("" when it is).

    Args:
        result: The solve.
        beyond_reach_mm: How far the target lies outside the sphere of radius L
            around the base, mm (<= 0 when inside).
    """
    err, ori = result.position_error_mm, result.orientation_error_rad
    if beyond_reach_mm > 0.0:
        return (
            f"target is {beyond_reach_mm:.3f} mm beyond the robot's reach (farther from the "
            f"base than its length); best effort is {err:.3f} mm and {ori:.4f} rad away"
        )
    if result.status == SolveStatus.OK:
        return ""
    if result.status == SolveStatus.AT_BOUND:
        return (
            f"a bending limit holds the tip {err:.3f} mm and {ori:.4f} rad from the target "
            f"(best effort within the limits)"
        )
    if result.status == SolveStatus.UNREACHABLE:
        return (
            f"target unreachable: the closest configuration within the limits is {err:.3f} mm "
            f"and {ori:.4f} rad from it"
        )
    return (
        f"solver stopped after {result.iterations} iterations, {err:.3f} mm and {ori:.4f} rad "
        f"from the target; raise max_iterations or send nearer targets"
    )


def beyond_reach_mm(target: DecodedTarget, reach_mm: float) -> float:
    """How far the target lies beyond ``reach_mm`` (the robot's length) from the base, mm
    (negative: within); finite for any finite target (no overflow of the squares)."""
    return math.hypot(*target.pose.position_mm) - reach_mm


def expired_message(sequence: int, age_ns: int, max_age_ns: int) -> str:
    """What an EXPIRED Solution tells its client: the age, the limit and what to do."""
    return (
        f"target sequence {sequence} was {age_ns / 1e6:.1f} ms old when taken up (its maximum "
        f"age {max_age_ns / 1e6:g} ms; the age counts from its send, beyond the least delay of "
        f"the link in the last 0.5 s): not solved, the robot holds its configuration; check the "
        f"link and the client's clock, or send a larger max_age_ms"
    )


def rejected_pose_error(target: DecodedTarget, code: int) -> InvalidTargetError:
    """The error answering a target whose pose the solver refused (the decoders accept none)."""
    return InvalidTargetError(
        f"Target sequence {target.sequence}: the solver rejected the pose {target.pose.as_tuple()} "
        f"(code {code}); send finite numbers and a unit quaternion",
        sequence=target.sequence,
        client_id=target.client_id,
    )
