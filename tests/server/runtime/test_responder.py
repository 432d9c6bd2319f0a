"""Answering targets without a transport: supersede, bad input, deadlines and their causes."""

from __future__ import annotations

import gc
import math
import re
import time

import numpy as np
import pytest

from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.codec import decode_error_reply, decode_solution, encode_target
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.server.core import kinematics as kin
from pdqik.server.core.solver import IkSolver
from pdqik.server.core.tracker import Tracker
from pdqik.server.runtime.clients import ClientTable
from pdqik.server.runtime.gc_monitor import GcMonitor
from pdqik.server.runtime.responder import Responder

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
def near_config(paper_robot):
    """A configuration that reaches NEAR: the stream starts there, so NEAR is a path step."""
    return IkSolver(paper_robot).solve(NEAR).configuration()


@pytest.fixture
def tracker(paper_robot, near_config):
    """What the robot is sent, without motion limits (their stage has tests of its own, and the
    responder's tests below are about supersede, bad input, ages and deadlines)."""
    t = Tracker(IkSolver(paper_robot), limited=False)
    t.reset(near_config)
    return t


#: A deadline no working machine misses (10 s): for tests of anything but the deadline, whose
#: answers must be OK however slowly a loaded or pinned machine runs them.
GENEROUS_DEADLINE_NS = 10_000_000_000


@pytest.fixture
def responder(paper_robot, tracker, wire):
    return Responder(
        paper_robot,
        tracker,
        deadline_ns=GENEROUS_DEADLINE_NS,
        publish_solution=wire.solutions.append,
        publish_error=wire.errors.append,
        gc_monitor=GcMonitor(),
    )


def _target(seq, pose=NEAR, robot_id="paper3", client="c1", stamp=None):
    """A target sent now by the client's monotonic clock (or at ``stamp``)."""
    sent = time.monotonic_ns() if stamp is None else stamp
    return encode_target(robot_id, seq, pose, client_send_time_ns=sent, client_id=client)


def _raw_target(**fields):
    base = dict(
        protocol_version=2, robot_id="paper3", sequence=7, x_mm=19.8, z_mm=148.5, qw=1.0, client_id="c1"
    )
    base.update(fields)
    return pb.Target(**base).SerializeToString()


def test_a_target_is_answered_with_a_configuration_that_reaches_it(paper_robot, responder, wire):
    now = time.monotonic_ns()
    assert responder.answer([(_target(5, stamp=now - 40_000), now)])
    sol = wire.sol()
    assert (sol.sequence, sol.client_send_time_ns, sol.server_receive_time_ns) == (5, now - 40_000, now)
    assert sol.status == WireStatus.OK and sol.message == "" and sol.client_id == "c1"
    assert 0.0 <= sol.target_age_us < 10_000.0  # its first target: the floor is its own delay
    config = [v for s in sol.sections for v in (s.theta_rad, s.phi_rad)]
    position, _ = kin.tip_pose(paper_robot, config)
    assert np.linalg.norm(position - np.array(NEAR.position_mm)) < 1e-5
    assert sol.server_send_time_ns >= now and sol.deadline_us == GENEROUS_DEADLINE_NS / 1e3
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
    # bounded: a certificate says no configuration reaches it, so there is no search
    assert sol.iterations <= 100
    config = [v for s in sol.sections for v in (s.theta_rad, s.phi_rad)]
    assert responder.tracker.published == pytest.approx(config)  # the stream goes on from it
    assert all(
        abs(s.theta_rad) <= lim + 1e-12
        for s, lim in zip(sol.sections, paper_robot.max_bending_rad(), strict=True)
    )


def _responder(paper_robot, tracker, wire, deadline_ns, monitor=None, **kw):
    return Responder(
        paper_robot,
        tracker,
        deadline_ns=deadline_ns,
        publish_solution=wire.solutions.append,
        publish_error=wire.errors.append,
        gc_monitor=monitor or GcMonitor(),
        **kw,
    )


def test_a_target_older_than_its_maximum_age_expires_unsolved_holding_the_configuration(
    paper_robot, tracker, wire
):
    r = _responder(paper_robot, tracker, wire, deadline_ns=GENEROUS_DEADLINE_NS)
    first = time.monotonic_ns()
    r.answer([(_target(1, stamp=first), first)])  # the floor: no delay at all
    held = [v for s in wire.sol().sections for v in (s.theta_rad, s.phi_rad)]
    now = time.monotonic_ns()
    r.answer([(_target(2, Pose((0.0, 30.0, 140.0)), stamp=now - 200_000_000), now)])  # sent 200 ms ago
    sol = wire.sol()
    assert (sol.status, sol.solve_status) == (WireStatus.EXPIRED, WireStatus.UNSPECIFIED)
    assert [v for s in sol.sections for v in (s.theta_rad, s.phi_rad)] == pytest.approx(held)
    assert math.isnan(sol.position_error_mm) and math.isnan(sol.orientation_error_rad)
    assert sol.iterations == 0 and sol.target_age_us >= 200_000.0 and sol.max_age_ms == 100.0
    assert re.search(
        r"target sequence 2 was \d+\.\d ms old when taken up \(its maximum age 100 ms", sol.message
    )
    assert tracker.published == pytest.approx(held)  # not solved: the robot holds it
    c = r.counters()
    assert (c.answered, c.expired, c.missed) == (2, 1, 0)  # the link was late, not the server


def test_a_target_that_allows_more_age_is_solved(paper_robot, tracker, wire):
    r = _responder(paper_robot, tracker, wire, deadline_ns=GENEROUS_DEADLINE_NS)
    first = time.monotonic_ns()
    r.answer([(_target(1, stamp=first), first)])  # the floor: no delay at all
    now = time.monotonic_ns()
    data = encode_target("paper3", 2, NEAR, now - 200_000_000, "c1", max_age_ms=500.0)
    r.answer([(data, now)])
    sol = wire.sol()
    assert sol.status == WireStatus.OK and sol.max_age_ms == 500.0 and sol.target_age_us >= 200_000.0


def test_the_deadline_runs_from_receipt_so_a_slow_link_is_no_miss_and_a_held_target_is(
    paper_robot, tracker, wire
):
    # a deadline of 1 s and a receipt 5 s back: neither side depends on how fast the machine is
    r = _responder(paper_robot, tracker, wire, deadline_ns=1_000_000_000)
    now = time.monotonic_ns()
    r.answer([(_target(1, stamp=now - 30_000_000), now)])  # 30 ms on the way: no miss
    assert wire.sol().status == WireStatus.OK and r.counters().missed == 0
    now = time.monotonic_ns()
    held = encode_target("paper3", 2, NEAR, now, "c1", max_age_ms=10_000.0)  # may wait 10 s
    r.answer([(held, now - 5_000_000_000)])  # taken in 5 s before it was answered
    sol = wire.sol()
    assert (sol.status, sol.solve_status) == (WireStatus.DEADLINE_MISSED, WireStatus.OK)
    assert re.search(
        r"sent \d+\.\d us after its 1000000 us deadline from receipt \(cause: scheduling\)", sol.message
    )
    c = r.counters()
    assert (c.missed, c.missed_scheduling, c.expired) == (1, 1, 0)


def test_a_late_answer_while_the_collector_ran_is_put_down_to_gc(paper_robot, tracker, wire):
    with GcMonitor() as monitor:
        r = _responder(paper_robot, tracker, wire, deadline_ns=1, monitor=monitor)
        received = time.monotonic_ns()
        gc.collect(0)
        r.answer([(_target(1), received)])
    assert r.counters().missed_gc == 1 and wire.sol().status == WireStatus.DEADLINE_MISSED


def test_one_stamp_from_the_future_expires_that_client_for_at_most_half_a_second(paper_robot, tracker, wire):
    r = _responder(paper_robot, tracker, wire, deadline_ns=GENEROUS_DEADLINE_NS)
    now = time.monotonic_ns()
    r.answer([(_target(1, stamp=now - 50_000), now)])
    r.answer([(_target(2, stamp=now + 1_000_000_000), time.monotonic_ns())])  # one stamp 1 s ahead
    start, seq, statuses = time.monotonic_ns(), 3, []
    while time.monotonic_ns() - start < 700_000_000 and seq < 10_000:  # good stamps for 0.7 s
        t = time.monotonic_ns()
        r.answer([(_target(seq, stamp=t - 50_000), t)])
        statuses.append((t - start, wire.sol().status))
        seq += 1
        time.sleep(0.002)
    assert statuses[0][1] == WireStatus.EXPIRED  # judged against the spike's floor
    assert all(st != WireStatus.EXPIRED for at, st in statuses if at > 500_000_000)


def test_sequence_zero_is_refused_by_name_and_takes_no_slot(paper_robot, tracker, wire):
    r = _responder(
        paper_robot, tracker, wire, deadline_ns=GENEROUS_DEADLINE_NS, clients=ClientTable(max_clients=1)
    )
    now = time.monotonic_ns()
    r.answer([(_target(0, client=f"squat{k}"), now) for k in range(5)])
    assert [wire.err(i).status for i in range(5)] == [WireStatus.INVALID_TARGET] * 5
    assert "has sequence 0: not solved; a client's sequences start at 1" in wire.err().message
    assert len(r.clients) == 0
    r.answer([(_target(1, client="operator"), now)])
    assert wire.sol().status == WireStatus.OK and wire.sol().client_id == "operator"


def test_ages_come_from_the_clients_clock_not_from_when_the_loop_took_the_target(paper_robot, tracker, wire):
    r = _responder(paper_robot, tracker, wire, deadline_ns=GENEROUS_DEADLINE_NS)
    now = time.monotonic_ns()
    r.answer([(_target(1, stamp=now), now)])  # the best case seen: its delay is the floor
    later = time.monotonic_ns()
    # sent 2 s ago by the client's clock, taken in just now (a stalled server's queue)
    r.answer([(_target(2, stamp=later - 2_000_000_000), later)])
    assert wire.sol().status == WireStatus.EXPIRED
    assert wire.sol().target_age_us == pytest.approx(2e6, rel=0.01)


def test_each_client_is_answered_with_only_its_own_superseded_sequences(responder, wire):
    now = time.monotonic_ns()
    batch = [(_target(s, client="a"), now) for s in (1, 2, 3)] + [
        (_target(s, client="b"), now) for s in (1, 2)
    ]
    responder.answer(batch)
    by_client = {wire.sol(i).client_id: wire.sol(i) for i in range(len(wire.solutions))}
    assert set(by_client) == {"a", "b"}
    assert (by_client["a"].sequence, list(by_client["a"].superseded_sequences)) == (3, [1, 2])
    assert (by_client["b"].sequence, list(by_client["b"].superseded_sequences)) == (2, [1])
    c = responder.counters()
    assert (c.received, c.answered, c.superseded) == (5, 2, 3)


def test_a_sequence_that_does_not_increase_is_not_solved_and_answered_superseded(responder, wire):
    now = time.monotonic_ns()
    responder.answer([(_target(5), now)])
    responder.answer([(_target(5), now), (_target(3), now)])
    assert len(wire.solutions) == 1
    assert [wire.err(i).status for i in range(2)] == [WireStatus.SUPERSEDED] * 2
    assert "is not above its last one (5)" in wire.err().message and wire.err().client_id == "c1"
    assert responder.counters().out_of_order == 2


def test_one_client_more_than_the_cap_is_answered_busy_naming_the_cap(paper_robot, tracker, wire):
    r = _responder(
        paper_robot, tracker, wire, deadline_ns=GENEROUS_DEADLINE_NS, clients=ClientTable(max_clients=2)
    )
    now = time.monotonic_ns()
    r.answer([(_target(1, client=c), now) for c in ("a", "b", "c")])
    assert len(wire.solutions) == 2
    err = wire.err()
    assert (err.status, err.client_id, err.sequence) == (WireStatus.BUSY, "c", 1)
    assert "is steered by 2 clients, the cap (pdq-server --max-clients 2)" in err.message
    assert r.counters().busy == 1


def test_an_over_long_payload_is_rejected_too_large_without_decoding(responder, wire):
    responder.take_too_large(16 << 20)
    assert wire.err().status == WireStatus.TOO_LARGE
    assert "16777216-byte Target payload is over the 1024-byte cap" in wire.err().message
    assert responder.counters().too_large == 1


def test_an_over_long_robot_id_is_never_echoed_back_whole(responder, wire):
    responder.answer([(_raw_target(robot_id="x" * 900), time.monotonic_ns())])
    err = wire.err()
    assert err.status == WireStatus.TOO_LARGE and len(err.message) < 400
    assert "(900 chars)" in err.message and err.robot_id == "paper3"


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


def test_abandon_answers_the_target_whose_answer_failed_with_internal_error(paper_robot, tracker, wire):
    def broken(_payload):
        raise RuntimeError("boom")

    r = Responder(
        paper_robot,
        tracker,
        deadline_ns=GENEROUS_DEADLINE_NS,
        publish_solution=broken,
        publish_error=wire.errors.append,
        gc_monitor=GcMonitor(),
    )
    r.take(_target(9), time.monotonic_ns())
    with pytest.raises(RuntimeError, match="boom"):
        r.flush()
    r.abandon("internal server error: boom")
    assert wire.err().status == WireStatus.INTERNAL_ERROR and wire.err().sequence == 9
    assert wire.err().client_id == "c1"
    assert r.flush() is False


def test_warm_up_publishes_nothing_and_leaves_fresh_counters_and_warm_start(responder, tracker, wire):
    responder.warm_up(20)
    assert wire.solutions == [] and wire.errors == []
    assert responder.counters().received == 0 and responder.window()[1].count == 0
    assert tracker.published == pytest.approx([0.01] * 6) and tracker.solver.configuration == pytest.approx(
        [0.01] * 6
    )


def test_miss_causes_tell_the_collector_the_solver_and_the_scheduler_apart():
    from pdqik.server.runtime.answer import MissCause, miss_cause

    ms = 1_000_000
    assert miss_cause(True, 0, 5 * ms, 5 * ms, ms) == MissCause.GC
    assert miss_cause(False, 2 * ms, 10_000, 10_000, ms) == MissCause.SCHEDULING  # queued
    assert miss_cause(False, 100_000, 2 * ms, 2 * ms, ms) == MissCause.SOLVER  # computed long
    assert miss_cause(False, 100_000, 2 * ms, ms // 4, ms) == MissCause.SCHEDULING  # preempted
    # on time after a short solve, late at the send stamp: held up after the solve
    assert miss_cause(False, 100_000, 20_000, 20_000, ms) == MissCause.SCHEDULING
