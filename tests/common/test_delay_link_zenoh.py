"""Real Zenoh sessions through the delaying forwarder (tests/support/link.py): a query's round trip
takes both delays, and a session whose connection the link cuts reconnects through it by itself."""

from __future__ import annotations

import time

import zenoh

from link import connect_through
from loopback import endpoint, free_port, listening_session, wait_for

KEY = "test/link/echo"


def test_a_query_through_the_link_takes_at_least_both_one_way_delays(delay_link):
    port = free_port()
    with listening_session(port) as server:
        queryable = server.declare_queryable(KEY, lambda q: (q.reply(KEY, b"pong"), q.drop()))
        link = delay_link(endpoint(port), delay_ms=15.0, jitter_ms=5.0, seed=2)
        with connect_through(link) as client:
            querier = client.declare_querier(KEY, timeout=5.0)
            assert wait_for(lambda: querier.matching_status.matching, 10.0)
            for _ in range(5):
                t0 = time.monotonic_ns()
                replies = list(querier.get())
                assert [r.ok.payload.to_bytes() for r in replies] == [b"pong"]
                assert time.monotonic_ns() - t0 >= 2 * 10_000_000  # never early: 2 x (D - J)
            querier.undeclare()
        queryable.undeclare()
    stats = link.stats()
    assert stats["up"]["delay_ms"]["p50"] >= 10.0 and stats["down"]["delay_ms"]["p50"] >= 10.0


def test_a_session_cut_by_the_link_reconnects_through_it_and_is_heard_again(delay_link):
    port = free_port()
    with listening_session(port) as server:
        heard = server.declare_subscriber(KEY, zenoh.handlers.FifoChannel(1024))
        link = delay_link(endpoint(port), delay_ms=2.0)
        with connect_through(link) as client:
            publisher = client.declare_publisher(KEY)

            def heard_after_put() -> bool:
                publisher.put(b"hello")
                return wait_for(heard.try_recv, 0.2) is not None

            assert wait_for(heard_after_put, 10.0, interval_s=0.05, attempts=200)
            assert link.cut() == 1
            while heard.try_recv() is not None:  # what was heard before the cut
                pass
            assert wait_for(heard_after_put, 10.0, interval_s=0.05, attempts=200)
        assert link.stats()["accepted"] >= 2
