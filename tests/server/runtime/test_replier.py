"""The Replier: query replies and the end of each query sent from a thread of its own, in the order
handed over, over real Zenoh sessions; a failed call costs only its query."""

from __future__ import annotations

import zenoh

from pdqik.proto import encoding
from pdqik.server.runtime.replier import Replier

from loopback import wait_for

KEY = "test/replier/info"


def _queries(sessions, count: int) -> tuple[list, list]:
    server, client = sessions
    queryable = server.declare_queryable(KEY, zenoh.handlers.FifoChannel(64))
    # a query that times out loses its late replies: 60 s, far beyond a loaded machine's stalls
    querier = client.declare_querier(KEY, timeout=60.0, consolidation=zenoh.ConsolidationMode.NONE)
    assert wait_for(lambda: querier.matching_status.matching, 5.0)
    handlers = [querier.get(handler=zenoh.handlers.FifoChannel(8)) for _ in range(count)]
    queries = [wait_for(queryable.try_recv, 30.0) for _ in range(count)]
    assert all(q is not None for q in queries)
    return queries, [*handlers, querier, queryable]


def _all_replies(handler) -> list:
    """Every reply of one query, until the query ends (recv raises once it has)."""
    out = []
    for _ in range(16):
        try:
            out.append(handler.recv())
        except zenoh.ZError:
            break
    return out


def test_replies_and_errors_go_out_in_order_and_finishing_ends_the_query(sessions):
    queries, keep = _queries(sessions, 2)
    replier = Replier()
    replier.reply(queries[0], KEY, b"one", encoding.ROBOT_INFO)
    replier.reply(queries[0], KEY, b"two", encoding.ROBOT_INFO)
    replier.reply_err(queries[1], b"busy", encoding.ERROR_REPLY)
    for q in queries:
        replier.finish(q)
    first, second = (_all_replies(h) for h in keep[:2])
    assert [r.ok.payload.to_bytes() for r in first] == [b"one", b"two"]
    assert [r.err.payload.to_bytes() for r in second] == [b"busy"]
    assert str(first[0].ok.encoding) == str(encoding.ROBOT_INFO)
    replier.close()
    stats = replier.stats()
    assert stats["replies_handed"] == stats["replies_done"] == 5 and stats["replies_failed"] == 0
    assert stats["reply_backlog_max"] >= 1 and stats["reply_longest_ms"] >= 0.0


def test_a_reply_to_a_finished_query_fails_alone_and_the_next_query_is_still_answered(sessions):
    queries, keep = _queries(sessions, 2)
    replier = Replier()
    replier.finish(queries[0])
    replier.reply(queries[0], KEY, b"too late", encoding.ROBOT_INFO)  # the query is gone: it raises
    replier.reply(queries[1], KEY, b"fine", encoding.ROBOT_INFO)
    replier.finish(queries[1])
    assert _all_replies(keep[0]) == []
    assert [r.ok.payload.to_bytes() for r in _all_replies(keep[1])] == [b"fine"]
    replier.close()
    assert replier.failed == 1 and replier.done == 4


def test_a_replier_without_room_says_so():
    replier = Replier(capacity=0)
    assert not replier.room()
    replier.close()
