"""What a solve's outcome means on the wire: its status, and the message a client reads.

The Solution itself is written by the compiled codec (wire_codec.py).
"""

from __future__ import annotations

from pdqik.proto.status import WireStatus
from pdqik.server.core.solver import IkResult, SolveStatus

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
