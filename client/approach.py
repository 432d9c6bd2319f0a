"""RobotClient.approach's terms: when an approach has settled, and what its failure means.

An approach streams one pose until the robot holds the server's answer for it (SETTLED_STATUSES);
when it does not settle in time, the last status names the cause: reach (NOT_CONVERGED), the
link or the client's clock (EXPIRED), the server's load (DEADLINE_MISSED), or the motion still
under way (LIMITED, SEARCHING).
"""

from __future__ import annotations

from pdqik.client.solution import Solution
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus

#: How long approach() streams its pose before it gives up, by default, s.
DEFAULT_APPROACH_TIMEOUT_S = 5.0
#: Answers after which approach() ends: the robot holds the server's answer for the pose.
SETTLED_STATUSES = frozenset({WireStatus.OK, WireStatus.AT_BOUND, WireStatus.UNREACHABLE})

#: What an approach that ends on each status means, and what to do.
_APPROACH_CAUSES = {
    WireStatus.EXPIRED: "the targets arrived older than their maximum age (latency or jitter of the "
    "link, a stalled client, or its clock): check the link, or raise ClientOptions.max_age_ms",
    WireStatus.DEADLINE_MISSED: "the server answered late (it is overloaded or its machine is busy): "
    "reduce the load or allow longer",
    WireStatus.LIMITED: "the robot was still moving there at its motion limits: allow longer",
    WireStatus.SEARCHING: "the server was still searching for a far solution: allow longer",
    WireStatus.NOT_CONVERGED: "the solver found no configuration: choose a nearer or reachable pose",
}


def approach_failure(pose: Pose, timeout_s: float, sol: Solution | None, first: int) -> str:
    """Why an approach of ``pose`` did not settle within ``timeout_s``: no answer to its targets
    (from sequence ``first`` on), or the last answer ``sol``'s status and what it means."""
    where = f"tip position {tuple(round(v, 3) for v in pose.position_mm)} mm"
    if sol is None or sol.sequence < first:
        return (
            f"no answer to the approach of {where} within {timeout_s:g} s; "
            "check that the server is present (wait_for_server)"
        )
    cause = _APPROACH_CAUSES.get(sol.status, "allow longer or choose a reachable pose")
    return (
        f"the approach of {where} did not settle within {timeout_s:g} s: last status "
        f"{sol.status.name} ({sol.message or 'no message'}), position error "
        f"{sol.position_error_mm:.3g} mm: {cause}"
    )
