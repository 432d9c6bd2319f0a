"""Answering targets without a transport: supersede, bad input, deadlines and their causes."""

from __future__ import annotations

import gc
import math
import time

import numpy as np
import pytest

from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.codec import decode_error_reply, decode_solution, encode_target
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.server.core import kinematics as kin
from pdqik.server.core.solver import IkSolver
from pdqik.server.runtime.gc_monitor import GcMonitor
from pdqik.server.runtime.responder import FAR_MAX_ITERATIONS, Responder

NEAR = Pose((19.8, 0.0, 148.5))


class Wire:
    """Collects what the responder publishes."""

    def __init__(self):
        self.solutions, self.errors = [], []

    def sol(self, i=-1):
        return decode_solution(self.solutions[i])

    def err(self, i=-1):
        return decode_error_reply(self.errors[i])


@pytest.fixture
def wire():
    return Wire()


@pytest.fixture(scope="module")
def solver(paper_robot):
    return IkSolver(paper_robot)


@pytest.fixture
def responder(paper_robot, solver, wire):
    solver.reset()
    return Responder(
        paper_robot,
        solver,
        deadline_ns=10_000_000,
        publish_solution=wire.solutions.append,
        publish_error=wire.errors.append,
        gc_monitor=GcMonitor(),
    )


def _target(seq, pose=NEAR, robot_id="paper3"):
    return encode_target(robot_id, seq, pose, client_send_time_ns=1000 + seq)


def _raw_target(**fields):
    base = dict(protocol_version=1, robot_id="paper3", sequence=7, x_mm=19.8, z_mm=148.5, qw=1.0)
    base.update(fields)
    return pb.Target(**base).SerializeToString()


def test_a_target_is_answered_with_a_configuration_that_reaches_it(paper_robot, responder, wire):
    now = time.monotonic_ns()
    assert responder.answer([(_target(5), now)])
    sol = wire.sol()
    assert (sol.sequence, sol.client_send_time_ns, sol.server_receive_time_ns) == (5, 1005, now)
    assert sol.status == WireStatus.OK and sol.message == ""
    config = [v for s in sol.sections for v in (s.theta_rad, s.phi_rad)]
    position, _ = kin.tip_pose(paper_robot, config)
    assert np.linalg.norm(position - np.array(NEAR.position_mm)) < 1e-5
    assert sol.server_send_time_ns >= now and sol.deadline_us == 10_000.0
    c = responder.counters()
    assert (c.received, c.answered, c.superseded, c.rejected, c.missed) == (1, 1, 0, 0, 0)
    assert c.last_sequence == 5 and c.last_target_ns == now


def test_only_the_newest_of_a_batch_is_solved_and_it_lists_the_superseded(responder, wire):
    now = time.monotonic_ns()
    responder.answer([(_target(s), now + s) for s in (1, 2, 3)])
    assert len(wire.solutions) == 1
    sol = wire.sol()
    assert sol.sequence == 3 and list(sol.superseded_sequences) == [1, 2]
    assert responder.counters().superseded == 2 and responder.counters().answered == 1


@pytest.mark.parametrize(
    "payload, status, sequence",
    [
        (b"\xff\xff\xff", WireStatus.DECODE_ERROR, None),
        (_raw_target(protocol_version=9), WireStatus.UNSUPPORTED_VERSION, 7),
        (_raw_target(protocol_version=0), WireStatus.UNSUPPORTED_VERSION, 7),
        (_raw_target(x_mm=math.nan), WireStatus.INVALID_TARGET, 7),
        (_raw_target(z_mm=math.inf), WireStatus.INVALID_TARGET, 7),
        (_raw_target(qw=0.0), WireStatus.INVALID_TARGET, 7),
        (_raw_target(qw=1.01), WireStatus.INVALID_TARGET, 7),
        (_raw_target(robot_id="other"), WireStatus.UNKNOWN_ROBOT, 7),
    ],
)
def test_each_bad_input_is_answered_with_its_status_and_a_message(responder, wire, payload, status, sequence):
    responder.answer([(payload, time.monotonic_ns())])
    assert wire.solutions == []
    err = wire.err()
    assert err.status == status and err.robot_id == "paper3" and len(err.message) > 20
    assert (err.sequence if err.HasField("sequence") else None) == sequence
    assert responder.counters().rejected == 1 and responder.counters().received == 1


def test_a_bad_target_does_not_supersede_the_good_one_before_it(responder, wire):
    now = time.monotonic_ns()
    responder.answer([(_target(1), now), (_raw_target(sequence=2, qw=0.0), now)])
    assert wire.sol().sequence == 1 and list(wire.sol().superseded_sequences) == []
    assert wire.err().sequence == 2


def test_a_quaternion_within_tolerance_is_normalised_and_solved(responder, wire):
    responder.answer([(_raw_target(qw=1.0005), time.monotonic_ns())])
    assert wire.errors == [] and wire.sol().status == WireStatus.OK


def test_a_target_far_outside_the_workspace_is_best_effort_unreachable_with_the_distance(
    paper_robot, responder, wire
):
    responder.answer([(_target(1, Pose((1000.0, 0.0, 0.0))), time.monotonic_ns())])
    sol = wire.sol()
    assert sol.status == sol.solve_status == WireStatus.UNREACHABLE
    assert f"{1000.0 - paper_robot.total_length_mm:.3f} mm beyond the robot's reach" in sol.message
    assert sol.position_error_mm > 800.0
    assert sol.iterations <= FAR_MAX_ITERATIONS  # bounded: the loop keeps its rate
    config = [v for s in sol.sections for v in (s.theta_rad, s.phi_rad)]
    assert responder.solver.configuration == pytest.approx(config)  # the stream goes on from it
    assert all(
        abs(s.theta_rad) <= lim + 1e-12
        for s, lim in zip(sol.sections, paper_robot.max_bending_rad(), strict=True)
    )


def test_a_tiny_budget_flags_every_answer_deadline_missed_and_counts_the_cause(paper_robot, solver, wire):
    r = Responder(
        paper_robot,
        solver,
        deadline_ns=1,
        publish_solution=wire.solutions.append,
        publish_error=wire.errors.append,
        gc_monitor=GcMonitor(),
    )
    for seq in range(1, 6):
        r.answer([(_target(seq), time.monotonic_ns())])
    assert [wire.sol(i).status for i in range(5)] == [WireStatus.DEADLINE_MISSED] * 5
    assert all(wire.sol(i).solve_status == WireStatus.OK for i in range(5))
    assert "deadline (cause: " in wire.sol().message
    c = r.counters()
    assert c.missed == 5 and c.missed_gc + c.missed_solver + c.missed_scheduling == 5


def test_a_miss_while_the_collector_ran_is_put_down_to_gc(paper_robot, solver, wire):
    with GcMonitor() as monitor:
        r = Responder(
            paper_robot,
            solver,
            deadline_ns=1,
            publish_solution=wire.solutions.append,
            publish_error=wire.errors.append,
            gc_monitor=monitor,
        )
        received = time.monotonic_ns()
        gc.collect(0)
        r.answer([(_target(1), received)])
    assert r.counters().missed_gc == 1 and "cause: gc" in wire.sol().message


def test_a_target_already_late_before_its_solve_is_put_down_to_scheduling(paper_robot, solver, wire):
    r = Responder(
        paper_robot,
        solver,
        deadline_ns=1_000_000,
        publish_solution=wire.solutions.append,
        publish_error=wire.errors.append,
        gc_monitor=GcMonitor(),
    )
    r.answer([(_target(1), time.monotonic_ns() - 5_000_000)])  # taken in 5 ms ago
    assert r.counters().missed_scheduling == 1 and "cause: scheduling" in wire.sol().message


def test_a_burst_of_10000_targets_is_fully_accounted_for(responder, wire):
    payloads = [_target(s) for s in range(1, 10_001)]
    now = time.monotonic_ns()
    for start in range(0, 10_000, 500):  # as the service drains it, in bounded batches
        responder.answer([(p, now) for p in payloads[start : start + 500]])
    solutions = [decode_solution(b) for b in wire.solutions]
    answered = {s.sequence for s in solutions}
    superseded = {q for s in solutions for q in s.superseded_sequences}
    assert len(solutions) == 20 and not answered & superseded
    assert answered | superseded == set(range(1, 10_001))
    c = responder.counters()
    assert (c.received, c.answered + c.superseded, c.rejected) == (10_000, 10_000, 0)


def test_abandon_answers_the_pending_target_with_internal_error(responder, wire):
    responder.take(_target(9), time.monotonic_ns())
    responder.abandon("internal server error: boom")
    assert wire.err().status == WireStatus.INTERNAL_ERROR and wire.err().sequence == 9
    assert responder.flush() is False


def test_warm_up_publishes_nothing_and_leaves_fresh_counters_and_warm_start(responder, solver, wire):
    responder.warm_up(20)
    assert wire.solutions == [] and wire.errors == []
    assert responder.counters().received == 0 and responder.window()[1].count == 0
    assert solver.configuration == pytest.approx([0.01] * 6)


def test_miss_causes_tell_the_collector_the_solver_and_the_scheduler_apart():
    from pdqik.server.runtime.answer import MissCause
    from pdqik.server.runtime.responder import miss_cause

    ms = 1_000_000
    assert miss_cause(True, 0, 5 * ms, 5 * ms, ms) == MissCause.GC
    assert miss_cause(False, 2 * ms, 10_000, 10_000, ms) == MissCause.SCHEDULING  # queued
    assert miss_cause(False, 100_000, 2 * ms, 2 * ms, ms) == MissCause.SOLVER  # computed long
    assert miss_cause(False, 100_000, 2 * ms, ms // 4, ms) == MissCause.SCHEDULING  # preempted
    # on time after a short solve, late at the send stamp: held up after the solve
    assert miss_cause(False, 100_000, 20_000, 20_000, ms) == MissCause.SCHEDULING
