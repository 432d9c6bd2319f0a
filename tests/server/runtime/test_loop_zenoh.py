"""The server loop with a real RobotService over real Zenoh sessions (integration): ticks, answers,
status, stop, recovery. The loop's own logic is tested without a network in test_loop.py."""

from __future__ import annotations

import threading
import time

import pytest
import zenoh

from pdqik.proto.codec import decode_error_reply, decode_server_status, decode_solution, encode_target
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.server.runtime.gc_monitor import GcMonitor
from pdqik.server.runtime.loop import ServerLoop
from pdqik.server.runtime.options import ServerOptions
from pdqik.server.runtime.service import RobotService

from loopback import connecting_session, drain, free_port, listening_session, wait_for

NEAR = Pose((19.8, 0.0, 148.5))


@pytest.fixture
def setup(paper_robot):
    port = free_port()
    server, client = listening_session(port), connecting_session(port)
    # targets queue before the loop runs: a deadline long enough that they do not expire
    options = ServerOptions(warmup_solves=5, status_hz=50.0, log_every_s=0.1, deadline_us=2e6)
    gc_monitor = GcMonitor()
    service = RobotService(server, paper_robot, options, gc_monitor)
    service.warm_up()
    keys = service.keys
    fifo = zenoh.handlers.FifoChannel
    subs = {
        name: client.declare_subscriber(getattr(keys, name), fifo(4096))
        for name in ("solution", "error", "status")
    }
    publisher = client.declare_publisher(keys.target)
    assert wait_for(lambda: publisher.matching_status.matching, 5.0)
    for pub in (service._pub_solution, service._pub_status, service._pub_error):
        assert wait_for(lambda pub=pub: pub.matching_status.matching, 5.0)
    yield ServerLoop([service], options, gc_monitor), service, publisher, subs
    client.close()
    server.close()


def test_ticks_run_on_schedule_and_the_stats_cover_them(setup):
    loop, *_ = setup
    t0 = time.monotonic()
    loop.run(max_ticks=300)
    elapsed = time.monotonic() - t0
    stats = loop.stats()
    assert stats["ticks"] == 300 and 0.29 < elapsed < 5.0
    assert stats["tick_lateness_us"]["count"] == 300
    assert set(stats["robots"]["paper3"]) >= {"counters", "receive_to_publish_us", "solve_time_us"}


def test_late_ticks_are_counted_by_what_the_loop_did_before_them(setup):
    loop, *_ = setup
    stop = threading.Event()

    def hog_the_gil():  # a pure-Python spinner takes the GIL for up to 5 ms at a time
        deadline = time.monotonic() + 2.0
        while not stop.is_set() and time.monotonic() < deadline:
            pass

    hog = threading.Thread(target=hog_the_gil, daemon=True)
    hog.start()
    try:
        loop.run(max_ticks=200)
    finally:
        stop.set()
        hog.join(timeout=5.0)
    stats = loop.stats()
    late = stats["late_ticks"]
    counted = sum(late[k] for k in ("after_answer", "after_empty_poll", "after_wait", "after_tick"))
    assert late["threshold_us"] == 5.0
    assert counted >= stats["ticks_later_than_us"]["5"] > 0  # the hog made ticks late
    assert counted <= stats["ticks"]
    # no target came: the loop slept and spun to each tick, and the hog held it off after that
    assert late["after_wait"] > 0 and late["after_answer"] == 0
    assert stats["tick_lateness_serving_us"]["count"] == 0  # no target: no serving tick
    hist = stats["histograms"]["tick_lateness"]
    assert (
        sum(hist["count"]) == stats["ticks"] and hist["max_ns"] / 1000.0 == stats["tick_lateness_us"]["max"]
    )


def test_queued_targets_are_answered_and_status_is_published_while_running(setup):
    loop, _service, publisher, subs = setup
    for seq in range(1, 4):
        publisher.put(encode_target("paper3", seq, NEAR, time.monotonic_ns(), client_id="c1"))
    time.sleep(0.1)
    loop.run(max_ticks=300)  # 0.3 s at 1 kHz, status at 50 Hz
    solutions = [decode_solution(s.payload.to_bytes()) for s in drain(subs["solution"], 1.0)]
    answered = {s.sequence for s in solutions} | {q for s in solutions for q in s.superseded_sequences}
    assert answered == {1, 2, 3}
    statuses = [decode_server_status(s.payload.to_bytes()) for s in drain(subs["status"], 1.0)]
    assert len(statuses) >= 5 and statuses[-1].received == 3
    # The targets were taken in at the start of the 0.3 s run: fresh at first, and stale
    # (holding the configuration) once 100 ms passed without a target.
    states = [WireStatus(s.state) for s in statuses]
    assert states[0] == WireStatus.OK and states[-1] == WireStatus.STALE
    assert states.index(WireStatus.STALE) > 0 and all(
        s == WireStatus.STALE for s in states[states.index(WireStatus.STALE) :]
    )
    assert "no target for" in statuses[-1].message
    serving = loop.stats()["tick_lateness_serving_us"]["count"]
    assert 0 < serving < 300  # the ticks while the targets were fresh, not the stale ones


def test_request_stop_from_another_thread_ends_the_run_promptly(setup):
    loop, *_ = setup
    timer = threading.Timer(0.2, loop.request_stop)
    timer.start()
    t0 = time.monotonic()
    loop.run(max_ticks=20_000)  # 20 s unless stopped
    assert time.monotonic() - t0 < 2.0 and loop.stop_requested
    timer.join(1.0)


def test_an_exception_in_a_robots_work_is_caught_and_the_loop_keeps_serving(setup):
    loop, service, publisher, subs = setup
    real_publish = service.responder.publish_solution
    failures = []

    def publish_failing_once(data):
        if not failures:
            failures.append(1)
            raise RuntimeError("transport hiccup")
        real_publish(data)

    service.responder.publish_solution = publish_failing_once
    publisher.put(encode_target("paper3", 1, NEAR, time.monotonic_ns(), client_id="c1"))
    time.sleep(0.1)
    loop.run(max_ticks=100)
    publisher.put(encode_target("paper3", 2, NEAR, time.monotonic_ns(), client_id="c1"))
    time.sleep(0.1)
    loop.run(max_ticks=100)
    err = decode_error_reply(wait_for(subs["error"].try_recv, 2.0).payload.to_bytes())
    assert err.status == WireStatus.INTERNAL_ERROR and err.sequence == 1
    assert "transport hiccup" in err.message
    assert decode_solution(wait_for(subs["solution"].try_recv, 2.0).payload.to_bytes()).sequence == 2
    assert service.internal_errors == 1


def test_with_a_poll_sleep_the_loop_still_answers_and_ticks(paper_robot):
    port = free_port()
    server, client = listening_session(port), connecting_session(port)
    try:
        options = ServerOptions(warmup_solves=5, poll_sleep_us=50.0, busy_hold_s=10.0, deadline_us=2e6)
        gc_monitor = GcMonitor()
        service = RobotService(server, paper_robot, options, gc_monitor)
        solutions = client.declare_subscriber(service.keys.solution, zenoh.handlers.FifoChannel(64))
        publisher = client.declare_publisher(service.keys.target)
        assert wait_for(lambda: publisher.matching_status.matching, 5.0)
        assert wait_for(lambda: service._pub_solution.matching_status.matching, 5.0)
        loop = ServerLoop([service], options, gc_monitor)
        publisher.put(encode_target("paper3", 1, NEAR, time.monotonic_ns(), client_id="c1"))
        time.sleep(0.1)
        loop.run(max_ticks=200)
        assert decode_solution(wait_for(solutions.try_recv, 2.0).payload.to_bytes()).sequence == 1
        assert loop.stats()["ticks"] == 200
    finally:
        client.close()
        server.close()
