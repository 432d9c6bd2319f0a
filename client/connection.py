"""`RobotClient`: one robot of a pdqik server, over Zenoh (protocol 2).

    with RobotClient.connect("paper3") as robot:
        robot.wait_for_server(timeout_s=5.0)
        seq = robot.send_target(Pose((19.8, 0.0, 148.5)))   # the 1 kHz stream (pub/sub)
        latest = robot.latest_solution()                    # non-blocking
        once = robot.solve(Pose((10.0, 0.0, 150.0)))        # one-shot query, for tools
        robot.info().sections

Each client has its own id (16 random hex digits unless given), sends it in every Target and
takes as its own only the answers that carry it: several clients of one robot never take each
other's answers. Its sequences start at 1. Callbacks (on_solution, on_presence, on_status) run
on Zenoh's threads: keep them short.
"""

from __future__ import annotations

import secrets
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import cast

import zenoh

from pdqik.client.approach import (
    DEFAULT_APPROACH_TIMEOUT_S,
    SETTLED_STATUSES,
    approach_failure,
)
from pdqik.client.errors import (
    ApproachTimeoutError,
    ClientError,
    ClientOptionsError,
    ProtocolMismatchError,
    QueryDroppedError,
    RequestTimeoutError,
    ServerAbsentError,
    ServerBusyError,
    ServerRejectedError,
    ServerUnreachableError,
)
from pdqik.client.inbox import Inbox, rejected
from pdqik.client.ledger import ANSWERED, DEFAULT_WINDOW, REJECTED, SequenceLedger
from pdqik.client.solution import RobotDescription, Solution
from pdqik.client.timing import RoundTripStats
from pdqik.proto import encoding, link_check
from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.codec import decode_error_reply, encode_target
from pdqik.proto.errors import ProtocolError
from pdqik.proto.keys import DEFAULT_PREFIX, RobotKeys
from pdqik.proto.limits import MAX_TARGET_AGE_MS, validate_client_id
from pdqik.proto.messages import decode_robot_info, decode_solution
from pdqik.proto.pose import Pose
from pdqik.proto.transport import TransportOptions, open_from_options, zenoh_config
from pdqik.proto.version import PROTOCOL_VERSION

DEFAULT_QUERY_TIMEOUT_S = 1.0
#: A query that ends without a reply this much sooner than its timeout was dropped by the
#: server (its query queue was full), not timed out.
DROPPED_BEFORE_TIMEOUT_S = 0.05


def new_client_id() -> str:
    """A fresh client id: 16 random hex digits."""
    return secrets.token_hex(8)


@dataclass(frozen=True)
class ClientOptions:
    """How a client reaches its robot.

    Attributes:
        robot_id: The robot to steer ([A-Za-z0-9_-]).
        prefix: Key prefix the server serves under.
        transport: Zenoh settings (the shared config helper's options; role "client").
        open_timeout_s: How long to retry opening the session, s.
        client_id: This client's id (1..64 of [A-Za-z0-9_-]); None = 16 random hex digits.
        ledger_window: Targets whose fate is kept (answered, superseded, rejected); a fate that
            arrives more than this many sends late is not counted.
        max_age_ms: Every Target's max_age_ms: the oldest it may be when the server takes it
            up, ms (0: the server's default, RobotInfo.max_target_age_ms; at most 10000).
    """

    robot_id: str
    prefix: str = DEFAULT_PREFIX
    transport: TransportOptions = field(default_factory=lambda: TransportOptions(role="client"))
    open_timeout_s: float = 10.0
    client_id: str | None = None
    ledger_window: int = DEFAULT_WINDOW
    max_age_ms: float = 0.0

    def __post_init__(self) -> None:
        if not self.open_timeout_s >= 0.0:
            raise ClientOptionsError(f"open_timeout_s = {self.open_timeout_s!r}, allowed >= 0 s")
        if self.ledger_window < 1:
            raise ClientOptionsError(f"ledger_window = {self.ledger_window!r}, allowed >= 1")
        if not 0.0 <= self.max_age_ms <= MAX_TARGET_AGE_MS:
            raise ClientOptionsError(
                f"max_age_ms = {self.max_age_ms!r}, allowed 0 (the server's default) to "
                f"{MAX_TARGET_AGE_MS:g} ms"
            )
        if self.client_id is not None:
            try:
                validate_client_id(self.client_id)
            except ProtocolError as exc:
                raise ClientOptionsError(str(exc)) from None


class RobotClient:
    """Streams targets to one robot and receives its own solutions, the status and presence."""

    def __init__(
        self,
        options: ClientOptions,
        *,
        session: zenoh.Session | None = None,
        on_solution: Callable[[Solution], None] | None = None,
        on_presence: Callable[[bool], None] | None = None,
        on_status: Callable[[pb.ServerStatus], None] | None = None,
    ) -> None:
        self.options = options
        self.keys = RobotKeys.for_robot(options.robot_id, options.prefix)
        self.client_id = options.client_id or new_client_id()
        self._own_session = session is None
        self._session = session or open_from_options(options.transport, timeout_s=options.open_timeout_s)
        self._on_presence = on_presence
        self._present = threading.Event()
        self.ledger = SequenceLedger(options.ledger_window)
        self.inbox = Inbox(self.client_id, self.ledger, on_solution, on_status)
        self._publisher = self._session.declare_publisher(
            self.keys.target,
            congestion_control=zenoh.CongestionControl.DROP,
            express=True,
            encoding=encoding.TARGET,
        )
        inbox = self.inbox
        self._subs = [
            self._session.declare_subscriber(self.keys.solution, inbox.on_solution_sample),
            self._session.declare_subscriber(self.keys.error, inbox.on_error_sample),
            self._session.declare_subscriber(self.keys.status, inbox.on_status_sample),
            self._session.liveliness().declare_subscriber(self.keys.alive, self._alive_cb, history=True),
        ]

    @classmethod
    def connect(cls, robot_id: str, transport: TransportOptions | None = None, **kwargs) -> RobotClient:
        """Opens a session with the shared config helper's options and returns the client."""
        opts = ClientOptions(robot_id=robot_id, transport=transport or TransportOptions(role="client"))
        return cls(opts, **kwargs)

    def __enter__(self) -> RobotClient:
        return self

    def __exit__(self, *_exc) -> None:
        self.close()

    def close(self) -> None:
        """Closes the session if this client opened it (otherwise undeclares its entities)."""
        if self._own_session:
            self._session.close()
        else:
            for sub in self._subs:
                sub.undeclare()
            self._publisher.undeclare()

    # -- the stream ------------------------------------------------------------------------------
    def send_target(self, pose: Pose) -> int:
        """Publishes one target; returns its sequence number (1, 2, ... per client).

        Raises:
            pdqik.proto.errors.InvalidTargetError: non-finite values or a non-unit quaternion.
        """
        sequence = self.ledger.next_sequence()
        opts = self.options
        self._publisher.put(
            encode_target(opts.robot_id, sequence, pose, time.monotonic_ns(), self.client_id, opts.max_age_ms)
        )
        return sequence

    def approach(
        self, pose: Pose, timeout_s: float = DEFAULT_APPROACH_TIMEOUT_S, rate_hz: float = 1000.0
    ) -> Solution:
        """Streams one pose until the robot has settled on its answer, and returns that answer.

        Settled means the first answer OK, AT_BOUND or UNREACHABLE (SETTLED_STATUSES): the
        robot holds the server's answer for this pose, no longer LIMITED or SEARCHING. The
        server moves the robot within its motion limits (answers LIMITED on the way, or
        SEARCHING while it looks for a far solution), so a first target far from where the
        robot is takes many ticks. Call this before a loop that renders forces or judges
        statuses, so that the loop starts where the robot is.

        Args:
            pose: The pose to reach.
            timeout_s: Give up after this long, s.
            rate_hz: How often the pose is sent, Hz (the server's limits are per second).

        Raises:
            ApproachTimeoutError: not settled within timeout_s (names the last status and what
                it means: reach, load, latency, no answer).
            ServerBusyError: the server refused this client BUSY (every client slot is taken).
            pdqik.proto.errors.InvalidTargetError: the pose is not a valid target.
        """
        if not (timeout_s >= 0.0 and rate_hz > 0.0):
            raise ClientOptionsError(
                f"approach(timeout_s={timeout_s!r}, rate_hz={rate_hz!r}): allowed timeout_s >= 0 s "
                "and rate_hz > 0 Hz"
            )
        period_s = 1.0 / rate_hz
        first = self.ledger.sent + 1
        deadline = time.monotonic() + timeout_s
        while True:
            self.send_target(pose)
            sol = self.inbox.latest
            if sol is not None and sol.sequence >= first and sol.status in SETTLED_STATUSES:
                return sol
            if time.monotonic() >= deadline:
                break
            time.sleep(period_s)
        error = self.inbox.last_error
        if (sol is None or sol.sequence < first) and isinstance(error, ServerBusyError):
            raise ServerBusyError(
                f"robot {self.options.robot_id!r} refused client {self.client_id!r} during the "
                f"approach: {error}",
                status=error.status,
                sequence=error.sequence,
            )
        raise ApproachTimeoutError(approach_failure(pose, timeout_s, sol, first))

    def latest_solution(self) -> Solution | None:
        """The newest solution to this client's targets (non-blocking), or None."""
        return self.inbox.latest

    @property
    def last_sequence(self) -> int:
        """The sequence number of the last target sent (0 before the first)."""
        return self.ledger.sent

    @property
    def round_trips(self) -> RoundTripStats:
        """Round trips of every answered target of this client (whole run)."""
        return self.inbox.round_trips

    @property
    def deadline_missed(self) -> int:
        """This client's solutions flagged DEADLINE_MISSED."""
        return self.inbox.counts["deadline_missed"]

    @property
    def not_ok(self) -> int:
        """This client's solutions with any status other than OK."""
        return self.inbox.counts["not_ok"]

    def accounting(self) -> dict[str, int]:
        """sent, answered, superseded, rejected and lost (the rest) for this client's targets."""
        return self.ledger.accounting()

    def latest_status(self) -> pb.ServerStatus | None:
        """The newest server health report, or None."""
        return self.inbox.status

    def last_error(self) -> ClientError | None:
        """The newest ErrorReply to this client (as an exception value, not raised)."""
        return self.inbox.last_error

    @property
    def server_present(self) -> bool:
        """True while the server holds the robot's liveliness token."""
        return self._present.is_set()

    def wait_for_server(self, timeout_s: float = 5.0) -> None:
        """Blocks until the server is present.

        Raises:
            ServerUnreachableError: this client's session reached no router or peer (the cause
                is named: nothing listens, a TLS failure, a refused session).
            ServerAbsentError: not present within timeout_s.
        """
        deadline = time.monotonic() + timeout_s
        if not self._present.wait(timeout_s):
            raise self._absent(timeout_s)
        # the token can arrive before the server's target subscriber is known here: targets put
        # before that would be dropped, so wait (bounded) until the publisher has a match
        while not _matching(self._publisher) and time.monotonic() < deadline:
            time.sleep(0.002)

    def _absent(self, timeout_s: float) -> ServerAbsentError:
        """Why no server is present: unreachable (with the link's cause), else absent."""
        absent = (
            f"no server serves robot {self.options.robot_id!r} (no token on {self.keys.alive!r} "
            f"within {timeout_s:g} s)"
        )
        info = self._session.info
        if not self._own_session or info.routers_zid() or info.peers_zid():
            user = link_check.LinkSettings.of(zenoh_config(self.options.transport)).user
            denied = f", or that the router's access rules let user {user!r} see it" if user else ""
            hint = f"start pdq-server with this robot, or check --connect{denied}"
            return ServerAbsentError(f"{absent}; {hint}")
        problem = link_check.explain_unconnected(zenoh_config(self.options.transport))
        return ServerUnreachableError(f"{absent}: it reached no Zenoh router or peer: {problem.message}")

    # -- one-shot queries --------------------------------------------------------------------------
    def solve(
        self, pose: Pose, timeout_s: float = DEFAULT_QUERY_TIMEOUT_S, max_age_ms: float = 0.0
    ) -> Solution:
        """Solves one target by query (request/reply), outside the stream: the solver's exact
        answer from the configuration the robot holds, searched like a far jump (nothing moves).

        Args:
            pose: The target pose.
            timeout_s: How long to wait for the reply, s.
            max_age_ms: Answer EXPIRED if the query waited longer than this in the server's
                queue, ms (0: no limit).

        Raises:
            RequestTimeoutError: no reply within timeout_s.
            QueryDroppedError: the server ended the query without a reply (its queue was full).
            ServerRejectedError: the server answered with an ErrorReply (BUSY: over its cap).
            ProtocolMismatchError: the reply did not decode.
        """
        sequence = self.ledger.next_sequence()
        payload = encode_target(
            self.options.robot_id, sequence, pose, time.monotonic_ns(), self.client_id, max_age_ms
        )
        try:
            data = self._query(self.keys.solve, payload, timeout_s, encoding.SOLUTION)
        except ServerRejectedError:
            self.ledger.mark(sequence, REJECTED)
            raise
        msg = _decode(decode_solution, data, "Solution")
        self.ledger.mark(sequence, ANSWERED)
        return Solution.from_message(msg, time.monotonic_ns())

    def info(self, timeout_s: float = DEFAULT_QUERY_TIMEOUT_S) -> RobotDescription:
        """The robot's geometry, limits, caps and server, from the server.

        Raises:
            RequestTimeoutError, QueryDroppedError, ServerRejectedError, ProtocolMismatchError:
                as for solve.
        """
        data = self._query(self.keys.info, None, timeout_s, encoding.ROBOT_INFO)
        msg = _decode(decode_robot_info, data, "RobotInfo")
        if msg.protocol_version != PROTOCOL_VERSION:
            raise ProtocolMismatchError(
                f"server speaks protocol version {msg.protocol_version}, this client "
                f"{PROTOCOL_VERSION}; upgrade the older side"
            )
        return RobotDescription.from_message(msg)

    def _query(self, key: str, payload: bytes | None, timeout_s: float, expected: zenoh.Encoding) -> bytes:
        start = time.monotonic()
        query_encoding = encoding.TARGET if payload is not None else None
        for reply in self._session.get(key, payload=payload, timeout=timeout_s, encoding=query_encoding):
            result = reply.result  # a Sample, or the ReplyError the queryable answered with
            if isinstance(result, zenoh.Sample):
                if not encoding.matches(result.encoding, expected):
                    raise ProtocolMismatchError(
                        f"reply on {key!r} has encoding {result.encoding}, expected {expected}; "
                        f"the server speaks another protocol version"
                    )
                return result.payload.to_bytes()
            err = _decode(decode_error_reply, result.payload.to_bytes(), "ErrorReply")
            raise rejected(err)
        elapsed = time.monotonic() - start
        if self.server_present and elapsed < timeout_s - DROPPED_BEFORE_TIMEOUT_S:
            raise QueryDroppedError(
                f"the query on {key!r} ended without a reply after {elapsed * 1000:.0f} ms (its "
                f"timeout was {timeout_s:g} s): the server's query queue was full; retry later"
            )
        raise RequestTimeoutError(
            f"no reply on {key!r} within {timeout_s:g} s; is the server running "
            f"(server_present={self.server_present})?"
        )

    def _alive_cb(self, sample: zenoh.Sample) -> None:
        present = sample.kind == zenoh.SampleKind.PUT
        if present:
            self._present.set()
        else:
            self._present.clear()
        if self._on_presence is not None:
            self._on_presence(present)


def _matching(publisher: zenoh.Publisher) -> bool:
    """True when a subscriber matches ``publisher``. zenoh's stub types ``matching_status`` as a
    bool; it returns a MatchingStatus, whose ``matching`` is that bool."""
    return cast(zenoh.MatchingStatus, publisher.matching_status).matching


def _decode(fn, data: bytes, what: str):
    try:
        return fn(data)
    except ProtocolError as exc:
        raise ProtocolMismatchError(f"the server's {what} did not decode: {exc}") from exc


__all__ = ["ClientOptions", "RobotClient", "ServerRejectedError", "new_client_id"]
