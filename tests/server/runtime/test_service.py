"""One robot's service over real Zenoh sessions on loopback, driven poll by poll from the test."""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass

import numpy as np
import pytest
import zenoh

from pdqik.proto.codec import (
    decode_error_reply,
    decode_robot_info,
    decode_solution,
    encode_target,
)
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.server.core import kinematics as kin
from pdqik.server.core.solver import IkSolver
from pdqik.server.runtime.gc_monitor import GcMonitor
from pdqik.server.runtime.options import ServerOptions
from pdqik.server.runtime.service import RobotService

from loopback import connecting_session, drain, free_port, listening_session, wait_for

NEAR = Pose((19.8, 0.0, 148.5))


@dataclass
class Rig:
    service: RobotService
    client: zenoh.Session
    target: zenoh.Publisher
    solutions: zenoh.Subscriber
    errors: zenoh.Subscriber
    status: zenoh.Subscriber

    def send(self, seq, pose=NEAR):
        stamp = time.monotonic_ns()
        self.target.put(encode_target("paper3", seq, pose, client_send_time_ns=stamp, client_id="c1"))

    def poll_until_taken(self, timeout_s=5.0):
        assert wait_for(self.service.poll, timeout_s), "the service never received the target"

    def solution(self):
        sample = wait_for(self.solutions.try_recv, 5.0)
        assert sample is not None, "no solution arrived"
        return decode_solution(sample.payload.to_bytes())

    def error(self):
        sample = wait_for(self.errors.try_recv, 5.0)
        assert sample is not None, "no error reply arrived"
        return decode_error_reply(sample.payload.to_bytes())


def _rig(paper_robot, **options):
    port = free_port()
    server, client = listening_session(port), connecting_session(port)
    # a deadline (2 s) that no loaded or pinned machine misses, unless a test sets its own
    opts = ServerOptions(warmup_solves=5, **{"deadline_us": 2e6, **options})
    service = RobotService(server, paper_robot, opts, GcMonitor())
    service.warm_up()
    # the stream starts at the configuration that reaches NEAR (the tests' pose): the approach
    # from the straight robot at the motion limits has tests of its own (core/test_tracker.py)
    service.tracker.reset(IkSolver(paper_robot).solve(NEAR).configuration())
    keys = service.keys
    fifo = zenoh.handlers.FifoChannel
    rig = Rig(
        service,
        client,
        client.declare_publisher(keys.target),
        client.declare_subscriber(keys.solution, fifo(1024)),
        client.declare_subscriber(keys.error, fifo(1024)),
        client.declare_subscriber(keys.status, fifo(64)),
    )
    assert wait_for(lambda: rig.target.matching_status.matching, 5.0), "no route to the service"
    for publisher in (service._pub_solution, service._pub_error, service._pub_status):
        assert wait_for(lambda publisher=publisher: publisher.matching_status.matching, 5.0), "no route back"
    return rig, server


@pytest.fixture
def rig(paper_robot):
    rig, server = _rig(paper_robot)
    yield rig
    rig.client.close()
    server.close()


def test_a_target_over_zenoh_is_answered_with_a_configuration_that_reaches_it(paper_robot, rig):
    rig.send(1)
    rig.poll_until_taken()
    sol = rig.solution()
    assert sol.sequence == 1 and sol.status == WireStatus.OK
    config = [v for s in sol.sections for v in (s.theta_rad, s.phi_rad)]
    position, _ = kin.tip_pose(paper_robot, config)
    assert np.linalg.norm(position - np.array(NEAR.position_mm)) < 1e-5
    assert len(sol.sections[0].cable_displacement_mm) == 3
    c = rig.service.responder.counters()
    assert (c.received, c.answered) == (1, 1)


def test_targets_queued_before_a_poll_are_superseded_by_the_newest(paper_robot):
    # A drain budget of 0.1 s: a loaded machine must not split the three into two polls.
    rig, server = _rig(paper_robot, drain_budget_us=100_000.0)
    try:
        for seq in (1, 2, 3):
            rig.send(seq)
        time.sleep(0.2)  # let all three reach the queue before the one poll
        rig.poll_until_taken()
        sol = rig.solution()
        assert sol.sequence == 3 and list(sol.superseded_sequences) == [1, 2]
        assert drain(rig.solutions, 0.1) == []
    finally:
        rig.client.close()
        server.close()


def test_undecodable_bytes_over_zenoh_get_an_error_reply(rig):
    rig.target.put(b"\x08\x01\x1a")  # truncated: field 3 (sequence) without its value
    rig.poll_until_taken()
    err = rig.error()
    assert err.status == WireStatus.DECODE_ERROR and "not a valid pdqik.v2.Target" in err.message
    assert rig.service.responder.counters().rejected == 1


def _query(rig, key, payload=None):
    querier = rig.client.declare_querier(key, timeout=5.0)
    assert wait_for(lambda: querier.matching_status.matching, 5.0), f"no queryable on {key}"
    replies = querier.get(payload=payload)
    assert wait_for(lambda: rig.service.queries.serve()[0], 5.0), "the query never reached the service"
    reply = wait_for(replies.try_recv, 5.0)
    assert reply is not None, "no reply"
    return reply


def test_info_query_returns_the_robot_geometry(paper_robot, rig):
    info = decode_robot_info(_query(rig, rig.service.keys.info).ok.payload.to_bytes())
    assert info.robot_id == "paper3" and info.key_prefix == "pdq"
    assert [s.length_mm for s in info.sections] == [55.0, 55.0, 55.0]
    assert info.sections[1].cable_offset_rad == pytest.approx(math.radians(40.0))
    assert rig.service.responder.counters().queries == 0  # counted at the tick


def test_info_tells_the_server_the_motion_limits_and_the_caps(paper_robot, rig):
    info = decode_robot_info(_query(rig, rig.service.keys.info).ok.payload.to_bytes())
    assert info.server_id == rig.service.identity.server_id and info.server_pid == os.getpid()
    assert info.max_cable_speed_mm_s == paper_robot.motion.max_cable_speed_mm_s
    assert info.max_bending_speed_rad_s == paper_robot.motion.max_bending_speed_rad_s
    assert (info.max_target_payload_bytes, info.max_string_chars, info.max_clients) == (1024, 64, 8)
    assert info.deadline_us == 2e6 and info.client_idle_s == 10.0


def test_queries_over_the_per_tick_cap_are_answered_busy_at_once(paper_robot):
    rig, server = _rig(paper_robot, queries_per_tick=1, query_queue=1, query_budget_us=1e5)
    try:
        querier = rig.client.declare_querier(rig.service.keys.info, timeout=5.0)
        assert wait_for(lambda: querier.matching_status.matching, 5.0)
        replies = [querier.get() for _ in range(5)]
        time.sleep(0.2)  # all five reach the ring before the tick
        assert rig.service.queries.serve() == (1, 4)
        got = [wait_for(r.try_recv, 5.0) for r in replies]
        assert sum(1 for g in got if g is not None and g.ok is not None) == 1
        errors = [g.err for g in got if g is not None and g.err is not None]
        busy = [decode_error_reply(e.payload.to_bytes()) for e in errors]
        assert len(busy) == 4
        assert all(b.status == WireStatus.BUSY and "over its query cap" in b.message for b in busy)
    finally:
        rig.client.close()
        server.close()


def test_no_target_for_longer_than_the_stale_time_is_stale_holding_the_configuration(paper_robot):
    rig, server = _rig(paper_robot, stale_ms=50.0)
    try:
        rig.send(4)
        rig.poll_until_taken()
        held = rig.service.solver.configuration
        assert rig.service.state(time.monotonic_ns())[0] == WireStatus.OK
        state, message = rig.service.state(time.monotonic_ns() + 60_000_000)
        assert state == WireStatus.STALE and "holding the configuration of sequence 4" in message
        assert rig.service.solver.configuration == held
    finally:
        rig.client.close()
        server.close()


def test_a_tiny_budget_flags_every_answer_deadline_missed_and_counts_the_misses(paper_robot):
    rig, server = _rig(paper_robot, deadline_us=1.0)
    try:
        for seq in (1, 2, 3):
            rig.send(seq)
            rig.poll_until_taken()
            sol = rig.solution()
            assert sol.status == WireStatus.DEADLINE_MISSED and sol.deadline_us == 1.0
            assert sol.solve_status != WireStatus.UNSPECIFIED and "deadline from receipt" in sol.message
        c = rig.service.responder.counters()
        assert c.missed == 3 and c.expired == 0
        assert c.missed_gc + c.missed_solver + c.missed_scheduling == 3
    finally:
        rig.client.close()
        server.close()


def test_liveliness_token_appears_and_disappears(rig):
    alive = rig.client.liveliness().declare_subscriber(
        rig.service.keys.alive, zenoh.handlers.FifoChannel(16), history=True
    )
    rig.service.declare_alive()
    put = wait_for(alive.try_recv, 5.0)
    assert put is not None and put.kind == zenoh.SampleKind.PUT
    assert str(put.key_expr) == "pdq/paper3/alive"
    rig.service.withdraw()
    gone = wait_for(alive.try_recv, 5.0)
    assert gone is not None and gone.kind == zenoh.SampleKind.DELETE


def test_recover_counts_the_error_and_the_pending_target_is_still_answered(rig):
    rig.service.responder.take(
        encode_target("paper3", 12, NEAR, time.monotonic_ns(), "c1"), time.monotonic_ns()
    )
    rig.service.recover(RuntimeError("boom"))  # it did not fail while answering that target
    assert rig.service.internal_errors == 1
    assert rig.service.responder.flush()
    assert rig.solution().sequence == 12


def test_an_over_long_payload_is_answered_too_large_without_being_read(rig):
    rig.target.put(b"\x08" * 60_000)  # under Zenoh's 64 KiB cap, over ours
    rig.poll_until_taken()
    err = rig.error()
    assert err.status == WireStatus.TOO_LARGE and "60000-byte Target payload" in err.message
    assert rig.service.responder.counters().too_large == 1


def test_every_put_carries_the_protobuf_encoding_with_the_message_name(rig):
    rig.send(1)
    rig.poll_until_taken()
    sample = wait_for(rig.solutions.try_recv, 5.0)
    assert str(sample.encoding) == "application/protobuf;pdqik.v2.Solution"


def test_a_robot_is_stale_before_its_first_target_and_after_the_stale_time():
    from pdqik.server.runtime.service import robot_state

    ms = 1_000_000
    assert robot_state(5 * ms, 0, 0, 100 * ms) == (WireStatus.STALE, "no target received yet")
    assert robot_state(150 * ms, 100 * ms, 7, 100 * ms) == (WireStatus.OK, "")
    state, why = robot_state(201 * ms, 100 * ms, 7, 100 * ms)
    assert state == WireStatus.STALE
    assert why == "no target for 101 ms (stale after 100 ms); holding the configuration of sequence 7"
