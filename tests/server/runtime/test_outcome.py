"""What a solve's outcome says on the wire: a message naming the distance for every non-OK outcome."""

from __future__ import annotations

from pdqik.proto.pose import Pose
from pdqik.server.core.solver import IkSolver, SolveStatus
from pdqik.server.runtime.outcome import solve_message


def test_messages_name_the_distance_for_every_non_ok_outcome(paper_robot):
    result = IkSolver(paper_robot).solve(Pose((19.8, 0.0, 148.5)))
    assert solve_message(result, beyond_reach_mm=-10.0) == ""
    assert "12.500 mm beyond the robot's reach" in solve_message(result, beyond_reach_mm=12.5)
    for status, word in [
        (SolveStatus.AT_BOUND, "bending limit"),
        (SolveStatus.UNREACHABLE, "unreachable"),
        (SolveStatus.NOT_CONVERGED, "iterations"),
    ]:
        text = solve_message(type(result)(status, result.values), beyond_reach_mm=-1.0)
        assert word in text and "mm" in text
