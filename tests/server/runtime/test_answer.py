"""What an answer says: the held configuration an EXPIRED Solution carries, the messages of the
answers that are not OK, the causes of a miss."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pdqik.proto.pose import Pose
from pdqik.server.core import kinematics as kin
from pdqik.server.core.layout import OUTPUT_OFFSET
from pdqik.server.core.solver import IkSolver, SolveStatus
from pdqik.server.core.tracker import Motion
from pdqik.server.runtime.answer import (
    MissCause,
    answer_message,
    held_row,
    miss_cause,
    missed_message,
    solve_message,
)


def test_the_held_row_holds_the_configuration_its_tip_and_nan_errors(paper_robot):
    solver = IkSolver(paper_robot)
    solver.solve(Pose((19.8, 0.0, 148.5)))
    row = held_row(solver, solver.configuration)
    nx = 2 * paper_robot.n_sections
    assert list(row[:nx]) == list(solver.configuration)
    position, _ = kin.tip_pose(paper_robot, list(solver.configuration))
    tip = row[nx + OUTPUT_OFFSET["tip_position_mm"] : nx + OUTPUT_OFFSET["tip_position_mm"] + 3]
    np.testing.assert_allclose(tip, position, atol=1e-9)
    assert math.isnan(row[nx + OUTPUT_OFFSET["position_error_mm"]])
    assert math.isnan(row[nx + OUTPUT_OFFSET["orientation_error_rad"]])
    assert row[nx + OUTPUT_OFFSET["iterations"]] == 0.0


def test_the_held_row_does_not_move_the_warm_start(paper_robot):
    solver = IkSolver(paper_robot)
    before = solver.configuration
    held_row(solver, (0.3, 0.1, -0.2, 1.0, 0.5, 2.0))
    assert solver.configuration == pytest.approx(before)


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


def test_a_held_back_answer_says_why_and_how_far_it_still_is(paper_robot):
    result = IkSolver(paper_robot).solve(Pose((19.8, 0.0, 148.5)))
    limits = paper_robot.motion
    assert "motion limits (20 mm/s of cable" in answer_message(Motion.LIMITED, result, limits, -1.0)
    assert "searching for a solution" in answer_message(Motion.SEARCHING, result, limits, -1.0)
    assert answer_message(Motion.ARRIVED, result, limits, -1.0) == ""


def test_a_late_answer_says_how_late_and_why_before_what_it_would_have_said():
    text = missed_message(2500, 1000.0, MissCause.SOLVER, "moving to the solution")
    assert (
        text == "sent 2.5 us after its 1000 us deadline from receipt (cause: solver); moving to the solution"
    )
    assert missed_message(2500, 1000.0, MissCause.GC, "").endswith("(cause: gc)")


@pytest.mark.parametrize(
    "gc_ran, wait_ns, solve_ns, cpu_ns, cause",
    [
        (True, 0, 2_000, 2_000, MissCause.GC),
        (False, 1_500, 100, 100, MissCause.SCHEDULING),  # late before its solve
        (False, 100, 200, 200, MissCause.SCHEDULING),  # on time after its solve: held up later
        (False, 100, 1_500, 1_400, MissCause.SOLVER),
        (False, 100, 1_500, 100, MissCause.SCHEDULING),  # preempted during its solve
    ],
)
def test_a_miss_is_put_down_to_one_cause(gc_ran, wait_ns, solve_ns, cpu_ns, cause):
    assert miss_cause(gc_ran, wait_ns, solve_ns, cpu_ns, deadline_ns=1_000) == cause
