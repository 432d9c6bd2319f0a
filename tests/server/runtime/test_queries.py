"""The queries of one robot over real Zenoh sessions: the waiting queue, the per-tick cap and
budget, BUSY at once when the queue is full, bad payloads answered with their error."""

from __future__ import annotations

from pdqik.proto.codec import decode_error_reply, encode_target
from pdqik.proto.keys import RobotKeys
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.server.runtime.queries import QueryServer
from pdqik.server.runtime.replier import Replier

from loopback import delivered_barrier, wait_for

KEYS = RobotKeys.for_robot("arm1")


class _Jobs:
    """Solve queries that take ``steps`` calls of step() each (0: answered when taken up); the
    real one is one_shot.OneShot, tested in test_one_shot.py."""

    def __init__(self, solved: list, steps: int = 0) -> None:
        self.solved, self.steps, self._left = solved, steps, 0

    @property
    def busy(self) -> bool:
        return self._left > 0

    def begin(self, target, _receive_ns):
        self.solved.append(target.sequence)
        self._left = self.steps
        return None if self.steps else b"solution"

    def step(self, _end_ns):
        self._left -= 1
        return b"solution" if self._left == 0 else None


def _server(session, solved: list, steps: int = 0, now_ns=lambda: 0, **caps) -> QueryServer:
    """A query server whose budget clock stands still by default: how many queries a tick takes
    up is then the caps' doing, never the machine's speed."""
    return QueryServer(session, KEYS, b"info", _Jobs(solved, steps), now_ns=now_ns, **caps)


_QUERIERS = []  # a querier that is garbage-collected cancels its queries: keep them


def _ask(sessions, key, count, payload=None):
    server, client = sessions
    querier = client.declare_querier(key, timeout=60.0)
    _QUERIERS.append(querier)
    assert wait_for(lambda: querier.matching_status.matching, 5.0)
    replies = [querier.get(payload=payload) for _ in range(count)]
    delivered_barrier(client, server)  # every query in the ring before the tick
    return replies


def test_queries_wait_for_their_tick_within_the_cap_and_are_all_answered(sessions):
    server, _ = sessions
    solved: list[int] = []
    queries = _server(server, solved, per_tick=2, budget_ns=10**9)
    target = encode_target("arm1", 5, Pose((0.0, 0.0, 100.0)), 1, "c1")
    replies = _ask(sessions, KEYS.solve, 5, target)
    assert [queries.serve() for _ in range(4)] == [(2, 0), (2, 0), (1, 0), (0, 0)]
    assert solved == [5] * 5
    assert all(wait_for(r.try_recv, 5.0).ok.payload.to_bytes() == b"solution" for r in replies)


def test_a_full_queue_answers_busy_at_once_naming_the_cap(sessions):
    server, _ = sessions
    queries = _server(server, [], per_tick=1, budget_ns=10**9, queue_depth=2)
    replies = _ask(sessions, KEYS.info, 6)
    assert queries.serve() == (1, 4)
    assert queries.serve() == (1, 0)  # the second waiting one, at the next tick
    got = [wait_for(r.try_recv, 5.0) for r in replies]
    busy = [decode_error_reply(g.err.payload.to_bytes()) for g in got if g.err is not None]
    assert len(busy) == 4 and all(b.status == WireStatus.BUSY for b in busy)
    assert "over its query cap (2 waiting, 1 per tick" in busy[0].message


def test_busy_replies_stop_at_the_per_tick_bound_the_rest_stay_in_the_ring(sessions):
    server, _ = sessions
    queries = _server(server, [], per_tick=1, budget_ns=10**9, queue_depth=1, busy_per_tick=2)
    _ask(sessions, KEYS.info, 6)
    assert queries.serve() == (1, 2)
    assert queries.serve() == (1, 2)
    assert queries.serve() == (0, 0)  # 1 + 2 + 1 + 2 = 6


def test_an_oversized_or_bad_solve_payload_is_answered_with_its_error(sessions):
    server, _ = sessions
    queries = _server(server, [], budget_ns=10**9)
    (big,) = _ask(sessions, KEYS.solve, 1, b"\x08" * 5000)
    queries.serve()
    err = decode_error_reply(wait_for(big.try_recv, 5.0).err.payload.to_bytes())
    assert err.status == WireStatus.TOO_LARGE and "5000-byte solve query payload" in err.message
    (none,) = _ask(sessions, KEYS.solve, 1)
    queries.serve()
    assert (
        decode_error_reply(wait_for(none.try_recv, 5.0).err.payload.to_bytes()).status
        == WireStatus.DECODE_ERROR
    )


def test_a_solve_under_way_is_worked_on_at_every_tick_and_the_queue_waits_behind_it(sessions):
    server, _ = sessions
    solved: list[int] = []
    queries = _server(server, solved, steps=3, per_tick=2, budget_ns=10**9)
    target = encode_target("arm1", 7, Pose((0.0, 0.0, 100.0)), 1, "c1")
    replies = _ask(sessions, KEYS.solve, 2, target)
    # tick 1 takes the first up (step 1), ticks 2-3 go on with it; tick 3 answers it and takes
    # the second up; ticks 4-5 finish that one
    assert [queries.serve() for _ in range(6)] == [(0, 0), (0, 0), (1, 0), (0, 0), (1, 0), (0, 0)]
    assert solved == [7, 7]
    assert all(wait_for(r.try_recv, 5.0).ok.payload.to_bytes() == b"solution" for r in replies)


def test_a_tick_whose_budget_is_spent_takes_up_only_its_first_query(sessions):
    server, _ = sessions
    clock = iter(range(0, 10**12, 1000))  # every reading 1 us later than the last
    queries = _server(server, [], per_tick=2, budget_ns=500, now_ns=lambda: next(clock))
    replies = _ask(sessions, KEYS.info, 3)
    assert [queries.serve() for _ in range(4)] == [(1, 0), (1, 0), (1, 0), (0, 0)]
    assert all(wait_for(r.try_recv, 5.0).ok is not None for r in replies)


def test_while_the_replier_is_full_a_tick_takes_no_queries_in_and_they_wait_in_their_ring(sessions):
    server, _ = sessions
    queries = _server(server, [], per_tick=2, budget_ns=10**9, replier=Replier(capacity=0))
    replies = _ask(sessions, KEYS.info, 2)
    assert queries.serve() == (0, 0) and queries.serve() == (0, 0)
    assert queries.held_back == 2
    queries.replier = Replier()  # room again: the queries left in the ring are answered
    assert queries.serve() == (2, 0)
    assert all(wait_for(r.try_recv, 5.0).ok.payload.to_bytes() == b"info" for r in replies)
