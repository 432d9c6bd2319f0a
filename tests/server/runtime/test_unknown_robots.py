"""Targets for robots served nowhere are answered UNKNOWN_ROBOT; served robots, robots served
elsewhere and floods beyond the per-tick budget are not."""

from __future__ import annotations

import time

import zenoh

from pdqik.proto.codec import decode_error_reply, encode_target
from pdqik.proto.keys import RobotKeys
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.server.runtime.unknown_robots import MAX_REPLIES_PER_TICK, UnknownRobotWatcher

from loopback import delivered_barrier, drain, wait_for

FIFO = zenoh.handlers.FifoChannel


def _target(robot_id: str, seq: int) -> bytes:
    return encode_target(robot_id, seq, Pose((0.0, 0.0, 100.0)), 0, client_id="c1")


def _serve_until(watcher: UnknownRobotWatcher, count: int, timeout_s: float = 3.0) -> None:
    deadline = time.monotonic() + timeout_s
    for _ in range(10_000):
        if watcher.answered + watcher.unanswered >= count or time.monotonic() > deadline:
            return
        watcher.serve()
        time.sleep(0.001)


def test_a_target_for_an_unknown_robot_gets_unknown_robot_with_its_sequence(sessions):
    server, client = sessions
    watcher = UnknownRobotWatcher(server, "pdq", ("paper3",))
    errors = client.declare_subscriber(RobotKeys.for_robot("ghost").error, FIFO(16))
    pub = client.declare_publisher(RobotKeys.for_robot("ghost").target)
    assert wait_for(lambda pub=pub: pub.matching_status.matching, 5.0)
    pub.put(_target("ghost", 41))
    _serve_until(watcher, 1)
    err = decode_error_reply(wait_for(errors.try_recv, 3.0).payload.to_bytes())
    assert (err.status, err.sequence, err.robot_id) == (WireStatus.UNKNOWN_ROBOT, 41, "ghost")
    assert "no server serves robot 'ghost'" in err.message and "paper3" in err.message
    assert watcher.stats()["answered"] == 1


def test_served_robots_and_robots_with_a_liveliness_token_are_left_alone(sessions):
    server, client = sessions
    watcher = UnknownRobotWatcher(server, "pdq", ("paper3",))
    token = client.liveliness().declare_token(RobotKeys.for_robot("other").alive)
    errors = client.declare_subscriber("pdq/*/error", FIFO(16))
    # the token has reached the watcher (it serves nothing yet: no target was sent)
    assert wait_for(lambda: watcher.serve() == 0 and watcher.stats()["served_elsewhere"], 30.0)
    for robot_id in ("paper3", "other"):
        pub = client.declare_publisher(RobotKeys.for_robot(robot_id).target)
        assert wait_for(lambda pub=pub: pub.matching_status.matching, 5.0)
        pub.put(_target(robot_id, 1))
    delivered_barrier(client, server)  # both targets are in the watcher's channel
    for _ in range(50):
        watcher.serve()
    # an UNKNOWN_ROBOT reply would be on its way now: one put after it on the same link is here
    delivered_barrier(server, client)
    assert drain(errors) == [] and watcher.answered == 0
    assert watcher.stats()["served_elsewhere"] == ["other"]
    token.undeclare()


def test_a_flood_is_answered_within_the_per_tick_budget_and_the_rest_counted(sessions):
    server, client = sessions
    watcher = UnknownRobotWatcher(server, "pdq", ("paper3",))
    errors = client.declare_subscriber(RobotKeys.for_robot("ghost").error, FIFO(64))
    pub = client.declare_publisher(
        RobotKeys.for_robot("ghost").target, congestion_control=zenoh.CongestionControl.BLOCK
    )
    assert wait_for(lambda pub=pub: pub.matching_status.matching, 5.0)
    flood = 3 * MAX_REPLIES_PER_TICK
    for seq in range(flood):
        pub.put(_target("ghost", seq))
    delivered_barrier(client, server)  # all of them in the watcher's channel before its first tick
    per_tick = []
    deadline = time.monotonic() + 5.0
    for _ in range(500):  # ticks, each 10 ms: 5 s
        if watcher.answered + watcher.unanswered >= flood or time.monotonic() >= deadline:
            break
        per_tick.append(watcher.serve())
        time.sleep(0.01)
    assert watcher.answered + watcher.unanswered == flood
    assert per_tick[0] == MAX_REPLIES_PER_TICK and watcher.unanswered > 0
    delivered_barrier(server, client)  # every reply put before it has arrived
    assert len(drain(errors)) == watcher.answered
