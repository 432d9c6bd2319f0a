"""The reusable Solution writer: the bytes decode to the answer given, and nothing leaks between calls."""

from __future__ import annotations

import pytest

from pdqik.proto.codec import decode_solution, decode_target, encode_target
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.server.solution_writer import SolutionWriter, solve_message
from pdqik.server.solver import IkSolver, SolveStatus
from pdqik.server.tendons import cable_displacements_mm


@pytest.fixture(scope="module")
def solved(paper_robot):
    solver = IkSolver(paper_robot)
    target = decode_target(encode_target("paper3", 42, Pose((19.8, 0.0, 148.5)), 777))
    return target, solver.solve(target.pose)


def _write(writer, target, result, **kw):
    args = dict(status=WireStatus.OK, server_receive_time_ns=100, server_send_time_ns=250,
                solve_time_us=4.5, deadline_us=1000.0)
    args.update(kw)
    return decode_solution(writer.write(target, result, **args))


def test_solution_carries_the_echoes_times_configuration_cables_and_errors(paper_robot, solved):
    target, result = solved
    sol = _write(SolutionWriter(paper_robot), target, result)
    assert (sol.robot_id, sol.sequence, sol.client_send_time_ns) == ("paper3", 42, 777)
    assert (sol.server_receive_time_ns, sol.server_send_time_ns) == (100, 250)
    assert (sol.status, sol.solve_status) == (WireStatus.OK, WireStatus.OK)
    assert [s.theta_rad for s in sol.sections] == list(result.theta_rad)
    assert [s.phi_rad for s in sol.sections] == list(result.phi_rad)
    cables = cable_displacements_mm(paper_robot, result.configuration())
    for section, want in zip(sol.sections, cables, strict=True):
        assert list(section.cable_displacement_mm) == pytest.approx(want, abs=1e-12)
    assert (sol.x_mm, sol.y_mm, sol.z_mm) == result.tip_position_mm
    assert (sol.qw, sol.qx, sol.qy, sol.qz) == result.tip_orientation_wxyz
    assert sol.position_error_mm == result.position_error_mm
    assert sol.iterations == result.iterations
    assert (sol.solve_time_us, sol.deadline_us) == (4.5, 1000.0)


def test_superseded_list_and_message_do_not_leak_into_the_next_solution(paper_robot, solved):
    target, result = solved
    writer = SolutionWriter(paper_robot)
    first = _write(writer, target, result, superseded=[40, 41], message="late",
                   status=WireStatus.DEADLINE_MISSED)
    assert list(first.superseded_sequences) == [40, 41] and first.message == "late"
    second = _write(writer, target, result)
    assert list(second.superseded_sequences) == [] and second.message == ""
    assert second.status == WireStatus.OK


def test_messages_name_the_distance_for_every_non_ok_outcome(solved):
    _, result = solved
    assert solve_message(result, beyond_reach_mm=-10.0) == ""
    assert "12.500 mm beyond the robot's reach" in solve_message(result, beyond_reach_mm=12.5)
    for status, word in [(SolveStatus.AT_BOUND, "bending limit"),
                         (SolveStatus.UNREACHABLE, "unreachable"),
                         (SolveStatus.NOT_CONVERGED, "iterations")]:
        text = solve_message(type(result)(status, result.values), beyond_reach_mm=-1.0)
        assert word in text and "mm" in text
