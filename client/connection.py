"""`RobotClient`: one robot of a pdqik server, over Zenoh.

    with RobotClient.connect("paper3") as robot:
        robot.wait_for_server(timeout_s=5.0)
        seq = robot.send_target(Pose((19.8, 0.0, 148.5)))   # the 1 kHz stream (pub/sub)
        latest = robot.latest_solution()                    # non-blocking
        once = robot.solve(Pose((10.0, 0.0, 150.0)))        # one-shot query, for tools
        robot.info().sections

Callbacks (on_solution, on_presence, on_status) run on Zenoh's threads: keep them short.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import cast

import zenoh

from pdqik.client.errors import (
    ClientError,
    ClientOptionsError,
    ProtocolMismatchError,
    RequestTimeoutError,
    ServerAbsentError,
    ServerRejectedError,
)
from pdqik.client.solution import RobotDescription, Solution
from pdqik.client.timing import RoundTripWindow
from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.codec import decode_error_reply, encode_target
from pdqik.proto.errors import ProtocolError
from pdqik.proto.keys import DEFAULT_PREFIX, RobotKeys
from pdqik.proto.messages import decode_robot_info, decode_server_status, decode_solution
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.proto.transport import TransportOptions, open_from_options
from pdqik.proto.version import PROTOCOL_VERSION

DEFAULT_QUERY_TIMEOUT_S = 1.0
SEQUENCE_SPAN = 2**40  # sequence numbers one client may use


@dataclass(frozen=True)
class ClientOptions:
    """How a client reaches its robot.

    Attributes:
        robot_id: The robot to steer ([A-Za-z0-9_-]).
        prefix: Key prefix the server serves under.
        transport: Zenoh settings (the shared config helper's options; role "client").
        open_timeout_s: How long to retry opening the session, s.
        round_trip_window: Round trips kept for percentiles.
        sequence_base: This client's sequence numbers are sequence_base + 1, + 2, ...; solutions
            outside [sequence_base + 1, sequence_base + 2^40) belong to another client of the same
            robot and are not taken as this client's (give each client of one robot its own base).
    """

    robot_id: str
    prefix: str = DEFAULT_PREFIX
    transport: TransportOptions = field(default_factory=lambda: TransportOptions(role="client"))
    open_timeout_s: float = 10.0
    round_trip_window: int = 10_000
    sequence_base: int = 0

    def __post_init__(self) -> None:
        if not 0 <= self.sequence_base < 2**63:
            raise ClientOptionsError(f"sequence_base = {self.sequence_base!r}, allowed [0, 2^63)")
        if not self.open_timeout_s >= 0.0:
            raise ClientOptionsError(f"open_timeout_s = {self.open_timeout_s!r}, allowed >= 0 s")
        if self.round_trip_window < 1:
            raise ClientOptionsError(f"round_trip_window = {self.round_trip_window!r}, allowed >= 1")


class RobotClient:
    """Streams targets to one robot and receives its solutions, status and presence."""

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
        self._own_session = session is None
        self._session = session or open_from_options(options.transport, timeout_s=options.open_timeout_s)
        self._on_solution, self._on_presence, self._on_status = on_solution, on_presence, on_status
        self._latest: Solution | None = None
        self._status: pb.ServerStatus | None = None
        self._last_error: ServerRejectedError | ProtocolMismatchError | None = None
        self._present = threading.Event()
        self._sequence = options.sequence_base
        self._own = range(options.sequence_base + 1, options.sequence_base + SEQUENCE_SPAN)
        self.answered: set[int] = set()
        self.superseded: set[int] = set()
        self.round_trips = RoundTripWindow(options.round_trip_window)
        self.solutions_received = 0
        self.errors_received = 0
        self.deadline_missed = 0  # solutions flagged DEADLINE_MISSED
        self.not_ok = 0  # solutions with any status other than OK
        self._publisher = self._session.declare_publisher(
            self.keys.target, congestion_control=zenoh.CongestionControl.DROP, express=True
        )
        self._subs = [
            self._session.declare_subscriber(self.keys.solution, self._solution_cb),
            self._session.declare_subscriber(self.keys.error, self._error_cb),
            self._session.declare_subscriber(self.keys.status, self._status_cb),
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
    def send_target(self, pose: Pose, sequence: int | None = None) -> int:
        """Publishes one target; returns its sequence number (auto-incremented unless given).

        Raises:
            pdqik.proto.errors.InvalidTargetError: non-finite values or a non-unit quaternion.
        """
        self._sequence = self._sequence + 1 if sequence is None else sequence
        self._publisher.put(encode_target(self.options.robot_id, self._sequence, pose, time.monotonic_ns()))
        return self._sequence

    def latest_solution(self) -> Solution | None:
        """The newest solution to this client's targets (non-blocking), or None."""
        return self._latest

    @property
    def last_sequence(self) -> int:
        """The sequence number of the last target sent (sequence_base before the first)."""
        return self._sequence

    def accounting(self) -> dict[str, int]:
        """sent, answered, superseded, lost for this client's targets so far (lost = the rest)."""
        sent = self._sequence - self.options.sequence_base
        answered = len(self.answered)
        superseded = len(self.superseded - self.answered)
        return {
            "sent": sent,
            "answered": answered,
            "superseded": superseded,
            "lost": sent - answered - superseded,
        }

    def latest_status(self) -> pb.ServerStatus | None:
        """The newest server health report, or None."""
        return self._status

    def last_error(self) -> ClientError | None:
        """The newest ErrorReply (as an exception value, not raised) for a streamed target."""
        return self._last_error

    @property
    def server_present(self) -> bool:
        """True while the server holds the robot's liveliness token."""
        return self._present.is_set()

    def wait_for_server(self, timeout_s: float = 5.0) -> None:
        """Blocks until the server is present.

        Raises:
            ServerAbsentError: not present within timeout_s.
        """
        deadline = time.monotonic() + timeout_s
        if not self._present.wait(timeout_s):
            raise ServerAbsentError(
                f"no server serves robot {self.options.robot_id!r} (no token on "
                f"{self.keys.alive!r} within {timeout_s:g} s); start pdq-server "
                "with this robot, or check --connect"
            )
        # the token can arrive before the server's target subscriber is known here: targets put
        # before that would be dropped, so wait (bounded) until the publisher has a match
        while not _matching(self._publisher) and time.monotonic() < deadline:
            time.sleep(0.002)

    # -- one-shot queries --------------------------------------------------------------------------
    def solve(self, pose: Pose, timeout_s: float = DEFAULT_QUERY_TIMEOUT_S) -> Solution:
        """Solves one target by query (request/reply), outside the stream.

        Raises:
            RequestTimeoutError: no reply within timeout_s.
            ServerRejectedError: the server answered with an ErrorReply.
            ProtocolMismatchError: the reply did not decode.
        """
        self._sequence += 1
        payload = encode_target(self.options.robot_id, self._sequence, pose, time.monotonic_ns())
        data = self._query(self.keys.solve, payload, timeout_s)
        msg = _decode(decode_solution, data, "Solution")
        return Solution.from_message(msg, time.monotonic_ns())

    def info(self, timeout_s: float = DEFAULT_QUERY_TIMEOUT_S) -> RobotDescription:
        """The robot's geometry, limits and tendon layout, from the server.

        Raises:
            RequestTimeoutError, ServerRejectedError, ProtocolMismatchError: as for solve.
        """
        msg = _decode(decode_robot_info, self._query(self.keys.info, None, timeout_s), "RobotInfo")
        if msg.protocol_version != PROTOCOL_VERSION:
            raise ProtocolMismatchError(
                f"server speaks protocol version {msg.protocol_version}, this client "
                f"{PROTOCOL_VERSION}; upgrade the older side"
            )
        return RobotDescription.from_message(msg)

    def _query(self, key: str, payload: bytes | None, timeout_s: float) -> bytes:
        for reply in self._session.get(key, payload=payload, timeout=timeout_s):
            result = reply.result  # a Sample, or the ReplyError the queryable answered with
            if isinstance(result, zenoh.Sample):
                return result.payload.to_bytes()
            err = _decode(decode_error_reply, result.payload.to_bytes(), "ErrorReply")
            raise _rejected(err)
        raise RequestTimeoutError(
            f"no reply on {key!r} within {timeout_s:g} s; is the server running "
            f"(server_present={self.server_present})?"
        )

    # -- callbacks (Zenoh threads) -----------------------------------------------------------------
    def _solution_cb(self, sample: zenoh.Sample) -> None:
        now = time.monotonic_ns()
        try:
            msg = decode_solution(sample.payload.to_bytes())
        except ProtocolError as exc:
            self._last_error = ProtocolMismatchError(f"undecodable Solution on {self.keys.solution!r}: {exc}")
            return
        own = self._own
        # another client's solution may have superseded this client's targets
        self.superseded.update(q for q in msg.superseded_sequences if q in own)
        if msg.sequence not in own:
            return  # another client's target on the same robot
        solution = Solution.from_message(msg, now)
        self.solutions_received += 1
        self.answered.add(msg.sequence)
        self.deadline_missed += msg.status == WireStatus.DEADLINE_MISSED
        self.not_ok += msg.status != WireStatus.OK
        trip = solution.round_trip
        assert trip is not None  # from_message was given the receive time
        self.round_trips.add(trip)
        self._latest = solution
        if self._on_solution is not None:
            self._on_solution(solution)

    def _error_cb(self, sample: zenoh.Sample) -> None:
        self.errors_received += 1
        try:
            self._last_error = _rejected(decode_error_reply(sample.payload.to_bytes()))
        except ProtocolError as exc:
            self._last_error = ProtocolMismatchError(f"undecodable ErrorReply on {self.keys.error!r}: {exc}")

    def _status_cb(self, sample: zenoh.Sample) -> None:
        try:
            self._status = decode_server_status(sample.payload.to_bytes())
        except ProtocolError:
            return
        if self._on_status is not None:
            self._on_status(self._status)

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


def _rejected(err: pb.ErrorReply) -> ServerRejectedError:
    seq = err.sequence if err.HasField("sequence") else None
    return ServerRejectedError(
        f"server rejected the request (status {err.status}): {err.message}", status=err.status, sequence=seq
    )
