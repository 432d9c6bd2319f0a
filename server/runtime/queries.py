"""One robot's queries (info and one-shot solve), served at the loop's ticks within a cap and a budget.

Both queryables hand their queries to a Zenoh ring channel: when it is full, Zenoh drops the
oldest query, which ends at its querier without a reply, and Zenoh's receive thread never
waits (a full FIFO channel would block it, and with it every target of every client on that
session). At each tick the queries are moved from the rings into one waiting queue of at most
``queue_depth``; those that find it full are answered at once with an ErrorReply STATUS_BUSY (a
reply_err that costs no solve; at most ``busy_per_tick`` per tick and within the tick's time
budget ``budget_ns``, the rest stay in the rings). Then at most ``per_tick`` waiting queries are
taken up within what is left of the budget (the first always runs); the others wait for the
next tick. A solve query is searched like a far jump (one_shot.py) from the configuration the
robot holds, without moving the stream's warm start: its search runs start by start within
the ticks' budgets until it is done, then it is answered (one query under way at a time; the
queue waits behind it). So a query flood costs the loop a bounded time per tick, the stream's
deadline does not pay for it, and a query's answer does not depend on the machine's speed.

The loop thread never makes a Zenoh call on a query: its replies and its end are handed to the
Replier (replier.py), whose thread sends them, so that a querier that stopped reading its socket
holds up that thread, never the loop. While the Replier's queue is full, a tick takes no queries
in (they wait in their rings; ``held_back`` counts those ticks).
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from typing import Protocol

import zenoh

from pdqik.proto import encoding
from pdqik.proto.codec import DecodedTarget, decode_target, encode_error_reply, error_reply_for
from pdqik.proto.errors import DecodeError, InvalidTargetError, ProtocolError
from pdqik.proto.limits import check_payload_size
from pdqik.proto.status import WireStatus
from pdqik.server.runtime.replier import Replier

_mono = time.monotonic_ns
#: Queries the ring of each queryable holds.
QUERY_RING_CAPACITY = 256
#: Queries answered per tick and robot, by default.
DEFAULT_QUERIES_PER_TICK = 2
#: Time per tick and robot for answering queries, by default, us.
DEFAULT_QUERY_BUDGET_US = 200.0
#: Queries answered BUSY per tick and robot beyond the cap, by default.
DEFAULT_BUSY_PER_TICK = 16
#: Queries waiting for their tick at most, per robot (32 ticks' worth at the default cap).
QUEUE_DEPTH = 64


class SolveJobs(Protocol):
    """What the query server needs of the one-shot solver (one_shot.OneShot is the real one)."""

    @property
    def busy(self) -> bool:
        """True while a query's search is under way."""
        ...

    def begin(self, target: DecodedTarget, receive_ns: int) -> bytes | None:
        """Takes up a query: its Solution when answered at once, else None (under way, or the
        target was rejected: then ``busy`` is False)."""
        ...

    def step(self, end_ns: int) -> bytes | None:
        """Works on the query under way until end_ns (at least one start); its Solution when done."""
        ...


class QueryServer:
    """The info and solve queryables of one robot.

    Args:
        session: The open session.
        keys: The robot's keys (info, solve, error).
        info: The serialized RobotInfo (the info reply).
        solve: The one-shot solver of the robot's solve queries.
        per_tick: Queries answered per tick, >= 1.
        budget_ns: Time per tick for them, ns (the first query of a tick always runs).
        busy_per_tick: Queries answered BUSY per tick beyond those.
        queue_depth: Queries waiting for their tick at most; one more is answered BUSY.
        now_ns: The clock of the budget and of the queries' receipt stamps, ns (the monotonic
            clock; a test passes its own, so that what a tick takes up does not depend on how
            fast the machine is).
        replier: Sends the replies and ends the queries (None: one of its own).

    Attributes:
        served: Queries answered with a reply or an error of their own.
        busy: Queries answered BUSY.
        held_back: Ticks that took no queries in because the Replier was full.
    """

    def __init__(
        self,
        session: zenoh.Session,
        keys,
        info: bytes,
        solve: SolveJobs,
        *,
        per_tick: int = DEFAULT_QUERIES_PER_TICK,
        budget_ns: int = round(DEFAULT_QUERY_BUDGET_US * 1000),
        busy_per_tick: int = DEFAULT_BUSY_PER_TICK,
        queue_depth: int = QUEUE_DEPTH,
        now_ns: Callable[[], int] = _mono,
        replier: Replier | None = None,
    ) -> None:
        self._now = now_ns
        self.keys = keys
        self.replier = replier if replier is not None else Replier()
        self._info = info
        self._solve = solve
        self.per_tick, self.budget_ns, self.busy_per_tick = per_tick, budget_ns, busy_per_tick
        self.queue_depth = queue_depth
        self._waiting: deque[tuple[zenoh.Query, bool, int]] = deque()  # (query, info?, receipt ns)
        self._active: zenoh.Query | None = None  # the solve query whose search is under way
        ring = zenoh.handlers.RingChannel
        self._rings = (
            session.declare_queryable(keys.info, ring(QUERY_RING_CAPACITY)),
            session.declare_queryable(keys.solve, ring(QUERY_RING_CAPACITY)),
        )
        self._busy_reply = encode_error_reply(
            keys.robot_id,
            WireStatus.BUSY,
            f"robot {keys.robot_id!r} is over its query cap ({queue_depth} waiting, {per_tick} per "
            f"tick within {budget_ns / 1000:g} us): not answered; retry later, or stream targets on "
            f"{keys.target}",
        )
        self.served = self.busy = self.held_back = 0
        self._turn = 0

    def serve(self) -> tuple[int, int]:
        """Takes in the queued queries and answers those whose turn it is, within the tick's time
        budget (the BUSY replies included; the first waiting query always runs); returns
        (served, busy)."""
        if not self.replier.room():  # its thread is held up by a querier's link: leave them waiting
            self.held_back += 1
            return 0, 0
        end_ns = self._now() + self.budget_ns
        busy = self._take_in(end_ns)
        served = self._continue(end_ns)
        waiting = self._waiting
        taken = served
        while waiting and self._active is None and taken < self.per_tick:
            if taken and self._now() >= end_ns:
                break
            taken += 1
            query, info, receive_ns = waiting.popleft()
            served += self._answer(query, info, receive_ns, end_ns)
        self.served += served
        self.busy += busy
        return served, busy

    def _continue(self, end_ns: int) -> int:
        """Works on the solve query under way within the tick's budget (at least one start); 1
        when it was answered now."""
        query = self._active
        if query is None:
            return 0
        data = self._solve.step(end_ns)
        if data is None:
            return 0
        self._active = None
        try:
            self.replier.reply(query, self.keys.solve, data, encoding.SOLUTION)
        finally:
            self.replier.finish(query)
        return 1

    def _take_in(self, end_ns: int) -> int:
        """Moves queries from the rings into the waiting queue (alternating, so that neither
        queryable starves); answers BUSY those that find it full, until ``end_ns`` or
        busy_per_tick; returns how many were BUSY."""
        busy = 0
        rings = (self._rings[self._turn], self._rings[1 - self._turn])
        self._turn ^= 1
        now = self._now
        for ring in rings:
            info = ring is self._rings[0]
            while len(self._waiting) < self.queue_depth or (busy < self.busy_per_tick and now() < end_ns):
                query = ring.try_recv()
                if query is None:
                    break
                if len(self._waiting) < self.queue_depth:
                    self._waiting.append((query, info, now()))
                    continue
                self.replier.reply_err(query, self._busy_reply, encoding.ERROR_REPLY)
                self.replier.finish(query)
                busy += 1
        return busy

    def _answer(self, query: zenoh.Query, info: bool, receive_ns: int, end_ns: int) -> int:
        """Answers an info query, or takes up a solve query (answered now, or its search under
        way: then the query is kept and answered by ``_continue``); returns 1 when answered."""
        try:
            if info:
                self.replier.reply(query, self.keys.info, self._info, encoding.ROBOT_INFO)
            elif self._begin_solve(query, receive_ns):
                self._active = query
                return self._continue(end_ns)
        except BaseException:
            self.replier.finish(query)
            raise
        self.replier.finish(query)
        return 1

    def _begin_solve(self, query: zenoh.Query, receive_ns: int) -> bool:
        """Takes up a solve query: replies when it is answered at once; True when its search is
        under way."""
        robot_id = self.keys.robot_id
        payload = query.payload
        try:
            if payload is None:
                raise DecodeError(
                    "solve query without a payload; send a serialized Target as the query payload"
                )
            check_payload_size(len(payload), "solve query")
            target = decode_target(payload.to_bytes(), expected_robot_id=robot_id)
        except ProtocolError as err:
            self.replier.reply_err(query, error_reply_for(robot_id, err), encoding.ERROR_REPLY)
            return False
        data = self._solve.begin(target, receive_ns)
        if data is not None:
            self.replier.reply(query, self.keys.solve, data, encoding.SOLUTION)
            return False
        if self._solve.busy:
            return True
        refused = InvalidTargetError(  # the solver refused the pose; the ErrorReply went to the error key
            f"Target sequence {target.sequence} was refused by the solver; see the ErrorReply on "
            f"{self.keys.error}",
            sequence=target.sequence,
            client_id=target.client_id,
        )
        self.replier.reply_err(query, error_reply_for(robot_id, refused), encoding.ERROR_REPLY)
        return False
