"""Answering targets sent to robots that no server serves.

A Target published on ``<p>/<id>/target`` for an id no server serves would reach
nobody, and the client would only see silence. This process watches every target key
under its prefix; a target for an id that it does not serve and that holds no
liveliness token (``<p>/<id>/alive``, i.e. no other server serves it either) is answered
on ``<p>/<id>/error`` with UNKNOWN_ROBOT and a message naming the robots served here.

It runs at the loop's ticks, never on the hot path: both subscriptions are ring
channels (when full they drop the oldest sample instead of blocking Zenoh's receive
thread), and at most MAX_REPLIES_PER_TICK answers go out per tick, so that a flood to a
wrong key cannot take the loop's time. Targets for served robots also land in the ring
(a wildcard matches them); they are skipped by one set lookup each.
"""

from __future__ import annotations

import zenoh

from pdqik.proto import encoding
from pdqik.proto.codec import encode_error_reply, peek_client_id, peek_sequence
from pdqik.proto.errors import InvalidRobotIdError
from pdqik.proto.keys import RobotKeys, alive_wildcard, robot_id_from_key, target_wildcard
from pdqik.proto.limits import SCAN_LIMIT_BYTES
from pdqik.proto.status import WireStatus

RING_CAPACITY = 256
MAX_SAMPLES_PER_TICK = 64
MAX_REPLIES_PER_TICK = 4


class UnknownRobotWatcher:
    """Answers targets for robots served nowhere (call serve() at ticks).

    Args:
        session: The server's open session.
        prefix: Key prefix of every robot.
        served: Robot ids this process serves.

    Attributes:
        answered: Targets answered UNKNOWN_ROBOT.
        unanswered: Targets for unknown robots left unanswered (over the per-tick budget).
    """

    def __init__(self, session: zenoh.Session, prefix: str, served: tuple[str, ...]) -> None:
        self._session = session
        self._prefix = prefix
        # a served robot's target, the common sample here, is skipped by one set lookup
        self._served_keys = frozenset(RobotKeys.for_robot(r, prefix).target for r in served)
        self._served_text = ", ".join(sorted(served))
        self._elsewhere: set[str] = set()
        self._targets = session.declare_subscriber(
            target_wildcard(prefix), zenoh.handlers.RingChannel(RING_CAPACITY)
        )
        self._alive = session.liveliness().declare_subscriber(
            alive_wildcard(prefix), zenoh.handlers.RingChannel(RING_CAPACITY), history=True
        )
        self.answered = 0
        self.unanswered = 0

    def _robot_id(self, key: str) -> str | None:
        """The robot id of ``<prefix>/<robot>/<leaf>``, or None for a key no client of ours
        builds (e.g. a chunk with '$'): nobody would listen for a reply to it."""
        try:
            return robot_id_from_key(key, self._prefix)
        except InvalidRobotIdError:
            return None

    def _update_alive(self) -> None:
        sample = self._alive.try_recv()
        while sample is not None:
            robot_id = self._robot_id(str(sample.key_expr))
            if robot_id is not None:
                if sample.kind == zenoh.SampleKind.PUT:
                    self._elsewhere.add(robot_id)
                else:
                    self._elsewhere.discard(robot_id)
            sample = self._alive.try_recv()

    def serve(self) -> int:
        """Answers the targets for unknown robots received since the last call; returns how many."""
        self._update_alive()
        replies = 0
        for _ in range(MAX_SAMPLES_PER_TICK):
            sample = self._targets.try_recv()
            if sample is None:
                break
            key = str(sample.key_expr)
            if key in self._served_keys:
                continue
            robot_id = self._robot_id(key)
            if robot_id is None or robot_id in self._elsewhere:
                continue
            if replies >= MAX_REPLIES_PER_TICK:
                self.unanswered += 1
                continue
            self._reply(robot_id, sample.payload.to_bytes()[:SCAN_LIMIT_BYTES])
            replies += 1
        self.answered += replies
        return replies

    def _reply(self, robot_id: str, data: bytes) -> None:
        message = (
            f"no server serves robot {robot_id!r} (this server serves "
            f"{self._served_text}); publish on {self._prefix}/<robot id>/target with a "
            f"served id, or start a server for {robot_id!r}"
        )
        reply = encode_error_reply(
            robot_id, WireStatus.UNKNOWN_ROBOT, message, peek_sequence(data), peek_client_id(data)
        )
        key = RobotKeys.for_robot(robot_id, self._prefix).error
        self._session.put(
            key, reply, encoding=encoding.ERROR_REPLY, congestion_control=zenoh.CongestionControl.DROP
        )

    def stats(self) -> dict:
        """Counters for --stats-json."""
        return {
            "answered": self.answered,
            "unanswered": self.unanswered,
            "served_elsewhere": sorted(self._elsewhere),
        }
