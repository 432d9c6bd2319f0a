"""Query replies sent, and queries finished, from a thread of their own: the loop never waits on a
querier's link.

A reply goes out on the link of the session that asked, and Zenoh gives it the congestion control
of the query (zenoh 1.10: a reply follows its query's QoS; ``Query.reply_err`` and the final reply
that finishing a query sends take no congestion setting at all). A querier that stopped reading
its socket fills its link's transmit queue, and a blocking reply then waits for room: up to
``wait_before_close`` (then Zenoh closes that link). Done from the loop thread, that wait stopped
every robot's stream (issue 20: a stuck peer sending 500 info queries/s held the loop for 1.1-1.3
s). So the loop only decides what to answer and encodes it; it hands each reply and each finished
query to the Replier, whose thread makes the Zenoh calls in order. A stuck querier then holds up
that thread (and the queries behind it), never the loop; the loop leaves queries waiting in their
rings while the Replier's queue is full (QueryServer), so memory stays bounded.

Counted (``stats()``): replies and finished queries handed over, calls that failed, the deepest
backlog and the longest single call (ms): how long a querier's link held the thread.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque

import zenoh

_log = logging.getLogger("pdqik.server")
_mono = time.monotonic_ns
#: Jobs (replies and finished queries) waiting at most.
DEFAULT_CAPACITY = 1024
#: How long close() lets the thread finish what is queued, s.
CLOSE_TIMEOUT_S = 2.0
_REPLY, _ERROR, _FINISH = range(3)


class Replier:
    """A thread that sends query replies and finishes queries, in the order handed over.

    Args:
        capacity: Jobs waiting at most (``room()`` is False beyond it).

    Attributes:
        handed: Jobs handed over (replies, errors, finished queries).
        done: Jobs carried out.
        failed: Zenoh calls that raised (the query is still finished).
        backlog_max: The deepest queue seen.
        longest_ns: The longest single Zenoh call, ns.
    """

    def __init__(self, capacity: int = DEFAULT_CAPACITY) -> None:
        self.capacity = capacity
        self._jobs: deque[tuple[int, zenoh.Query, str, bytes, zenoh.Encoding | str]] = deque()
        self._cond = threading.Condition()
        self._closed = False
        self.handed = self.done = self.failed = self.backlog_max = self.longest_ns = 0
        self._thread = threading.Thread(target=self._run, name="pdq-replier", daemon=True)
        self._thread.start()

    def room(self) -> bool:
        """True while more jobs can be handed over."""
        return len(self._jobs) < self.capacity

    def reply(
        self, query: zenoh.Query, key_expr: str, payload: bytes, encoding: zenoh.Encoding | str
    ) -> None:
        """Queues ``query.reply(key_expr, payload, encoding=encoding)``."""
        self._hand((_REPLY, query, key_expr, payload, encoding))

    def reply_err(self, query: zenoh.Query, payload: bytes, encoding: zenoh.Encoding | str) -> None:
        """Queues ``query.reply_err(payload, encoding=encoding)``."""
        self._hand((_ERROR, query, "", payload, encoding))

    def finish(self, query: zenoh.Query) -> None:
        """Queues ``query.drop()``: the querier's final reply (after the replies queued before it)."""
        self._hand((_FINISH, query, "", b"", ""))

    def _hand(self, job: tuple[int, zenoh.Query, str, bytes, zenoh.Encoding | str]) -> None:
        with self._cond:
            self._jobs.append(job)
            self.handed += 1
            self.backlog_max = max(self.backlog_max, len(self._jobs))
            self._cond.notify()

    def _run(self) -> None:
        while True:
            with self._cond:
                while not self._jobs and not self._closed:
                    self._cond.wait()
                if not self._jobs:
                    return
                kind, query, key_expr, payload, enc = self._jobs.popleft()
            t0 = _mono()
            try:
                if kind == _REPLY:
                    query.reply(key_expr, payload, encoding=enc)
                elif kind == _ERROR:
                    query.reply_err(payload, encoding=enc)
                else:
                    query.drop()
            except Exception as exc:  # a failed reply costs that query only
                self.failed += 1
                if self.failed <= 10:
                    _log.warning("pdq-server: a query reply failed: %s: %s", type(exc).__name__, exc)
            self.longest_ns = max(self.longest_ns, _mono() - t0)
            self.done += 1

    def close(self, timeout_s: float = CLOSE_TIMEOUT_S) -> None:
        """Lets the thread carry out what is queued (``timeout_s`` at most), then stops it."""
        with self._cond:
            self._closed = True
            self._cond.notify()
        self._thread.join(timeout_s)

    def stats(self) -> dict:
        """What it did: jobs handed over and done, failures, deepest backlog, longest call (ms)."""
        return {
            "replies_handed": self.handed,
            "replies_done": self.done,
            "replies_failed": self.failed,
            "reply_backlog_max": self.backlog_max,
            "reply_longest_ms": self.longest_ns / 1e6,
        }
