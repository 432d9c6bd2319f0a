"""What an answer tells its client: its wire status, its message, why it missed its deadline, the
configuration an EXPIRED answer holds, and the record the responder's hooks receive.

The hot path writes none of it in Python: the compiled answer step (answer_step.py) maps the
Tracker's row to the wire statuses and writes the Solution, and an OK answer on time has no
message. What is here is for the answers that need words (LIMITED, SEARCHING, the solver's other
outcomes, EXPIRED, DEADLINE_MISSED), for one-shot queries, and for the hooks (the live viewer's
relay, the ROS 2 face), which get an ``Answer`` only when one listens.
"""

from __future__ import annotations

import ctypes
import math
from enum import IntEnum
from typing import NamedTuple

from pdqik.proto.codec import DecodedTarget
from pdqik.proto.errors import InvalidTargetError
from pdqik.proto.status import WireStatus
from pdqik.server.core.layout import OUTPUT_EXTRA
from pdqik.server.core.result import IkResult, SolveStatus, result_of_row
from pdqik.server.core.robot import MotionLimits
from pdqik.server.core.solver import IkSolver
from pdqik.server.core.tracker import Motion

#: The wire status of each solver outcome.
SOLVE_TO_WIRE = {
    SolveStatus.OK: WireStatus.OK,
    SolveStatus.AT_BOUND: WireStatus.AT_BOUND,
    SolveStatus.UNREACHABLE: WireStatus.UNREACHABLE,
    SolveStatus.NOT_CONVERGED: WireStatus.NOT_CONVERGED,
}
_CODE_TO_WIRE = tuple(SOLVE_TO_WIRE.get(s, WireStatus.INTERNAL_ERROR) for s in SolveStatus)


class MissCause(IntEnum):
    """Why a target missed its deadline (NONE = it did not)."""

    NONE = 0
    GC = 1
    SOLVER = 2
    SCHEDULING = 3


class Answer(NamedTuple):
    """One streamed target answered with a Solution, as the responder's hook receives it.

    Attributes:
        target: The target answered.
        payload: The serialized Solution.
        status: The wire status sent to the client.
        solve_status: The solver's own outcome for the goal, as a wire status.
        cause: Why it missed its deadline (MissCause.NONE when it did not).
        code: The status code (SolveStatus value) of the configuration sent.
        motion: What the configuration sent is doing (tracker.Motion value).
        row: The answer's row (layout.OUTPUT_FIELDS): the configuration sent, its tip, errors.
        solve_ns: Solver wall time, ns (0 for an expired target).
        send_ns: The Solution's server send stamp (monotonic clock), ns.
        receive_to_publish_ns: Receipt of the target to the return of its publish, ns.
    """

    target: DecodedTarget
    payload: bytes
    status: WireStatus
    solve_status: WireStatus
    cause: MissCause
    code: int
    motion: int
    row: tuple[float, ...]
    solve_ns: int
    send_ns: int
    receive_to_publish_ns: int

    @property
    def missed(self) -> bool:
        """True when the answer missed its deadline."""
        return self.cause != MissCause.NONE

    def result(self) -> IkResult:
        """The IkResult of what was sent, read from its row."""
        return result_of_row(self.code, self.row)


def solve_wire_status(code: int) -> WireStatus:
    """The wire status of a solver outcome (SolveStatus value)."""
    return _CODE_TO_WIRE[code]


def miss_cause(gc_ran: bool, wait_ns: int, solve_ns: int, cpu_ns: int, deadline_ns: int) -> MissCause:
    """Why a late answer was late (see responder.py).

    Args:
        gc_ran: The collector ran between receipt and send.
        wait_ns: The target's receipt to the start of the solve, ns.
        solve_ns: The solve's wall time, ns.
        cpu_ns: The solve's CPU time, ns.
        deadline_ns: The budget, ns.
    """
    if gc_ran:
        return MissCause.GC
    if wait_ns > deadline_ns:  # late before its solve: queued or not running
        return MissCause.SCHEDULING
    if wait_ns + solve_ns <= deadline_ns:  # on time after its solve: held up afterwards
        return MissCause.SCHEDULING
    return MissCause.SOLVER if 2 * cpu_ns >= solve_ns else MissCause.SCHEDULING


def held_row(solver: IkSolver, configuration: tuple[float, ...]) -> ctypes.Array[ctypes.c_double]:
    """The output row of ``configuration`` (what the robot holds) without a target: what an
    EXPIRED Solution carries (the configuration, its tip, NaN errors, 0 iterations)."""
    x = (ctypes.c_double * len(configuration))(*configuration)
    row = (ctypes.c_double * (len(configuration) + OUTPUT_EXTRA))()
    solver.held_row(x, row)
    return row


# -- the messages ------------------------------------------------------------------------------
def answer_message(motion: int, result: IkResult, limits: MotionLimits, beyond_reach_mm: float) -> str:
    """What a streamed answer whose status is not OK tells its client (``result``: of what was
    sent, its status the goal's when it is there)."""
    if motion == Motion.ARRIVED:
        return solve_message(result, beyond_reach_mm)
    return motion_message(Motion(motion), result, limits)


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


def missed_message(late_ns: int, deadline_us: float, cause: MissCause, message: str) -> str:
    """A late answer's message: how late, why, then what it would have said."""
    detail = (
        f"sent {late_ns / 1000:.1f} us after its {deadline_us:.0f} us deadline "
        f"from receipt (cause: {cause.name.lower()})"
    )
    return f"{detail}; {message}" if message else detail


def beyond_reach_mm(position_mm: tuple[float, float, float], reach_mm: float) -> float:
    """How far a target position lies beyond ``reach_mm`` (the robot's length) from the base, mm
    (negative: within); finite for any finite target (no overflow of the squares)."""
    return math.hypot(*position_mm) - reach_mm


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
