"""The paced client of `pdq-bench loop`: sends targets on absolute deadlines, stamps every reply.

Replies are stamped in Zenoh's receive callback by default (no Python thread to wake:
one wake-up fewer per reply than a thread blocked in a FIFO channel's ``recv()``,
which remains as an option), while the main thread paces the sends by sleeping and
spinning only briefly: a client that busy-polls as well as the server was far worse
on 2 cores. Decoding waits until the run is over, so that the receive path does
nothing but stamp.

The receiver thread ends when the session closes (``recv`` then raises): closing the
session, not undeclaring the subscriber, is what is safe while a thread blocks in
``recv``.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

import zenoh

from pdqik.bench.errors import BenchError
from pdqik.proto import encoding
from pdqik.proto.codec import decode_error_reply, decode_solution, encode_target
from pdqik.proto.keys import RobotKeys
from pdqik.proto.pose import Pose
from pdqik.proto.transport import TransportOptions, open_from_options

_mono = time.monotonic_ns
_REPLY_CAPACITY = 1 << 20  # never push back on the server during a run
RECEIVE_MODES = ("callback", "thread", "poll")


@dataclass
class Received:
    """What came back, decoded after the run.

    Attributes:
        solutions: (client receive ns, decoded Solution) in arrival order.
        errors: Decoded ErrorReply messages.
        undecodable: Replies that did not decode (should stay 0).
    """

    solutions: list = field(default_factory=list)
    errors: list = field(default_factory=list)
    undecodable: int = 0


class BenchClient:
    """A Zenoh client session for one robot's target/solution/error keys.

    Args:
        robot_id: The robot to drive.
        connect: The server's endpoint, e.g. "tcp/127.0.0.1:7447".
        prefix: Key prefix.
        receive: "callback" (stamp in Zenoh's callback), "thread" (a thread blocked in
            ``recv()``) or "poll" (the caller polls with poll_replies(): one thread, which
            busy-waits for its replies).
    """

    def __init__(
        self,
        robot_id: str,
        connect: str,
        prefix: str = "pdq",
        receive: str = "callback",
        client_id: str = "bench",
    ) -> None:
        if receive not in RECEIVE_MODES:
            raise ValueError(f"receive mode {receive!r} is not one of {RECEIVE_MODES}")
        self.keys = RobotKeys.for_robot(robot_id, prefix)
        self.robot_id = robot_id
        self.client_id = client_id
        self.session = open_from_options(TransportOptions(role="client", connect=(connect,)))
        self._alive = self.session.liveliness().declare_subscriber(
            self.keys.alive, zenoh.handlers.FifoChannel(16), history=True
        )
        self._raw: list[tuple[int, bytes]] = []
        self._callback = receive == "callback"
        # one of the two: the stamping callback's subscriber, or the channel the caller reads
        self._stamping: zenoh.Subscriber[None] | None = None
        self._solutions: zenoh.Subscriber[zenoh.Handler[zenoh.Sample]] | None = None
        if self._callback:
            store = self._raw.append

            def stamp(sample: zenoh.Sample) -> None:
                store((_mono(), sample.payload.to_bytes()))

            self._stamping = self.session.declare_subscriber(self.keys.solution, stamp)
        else:
            self._solutions = self.session.declare_subscriber(
                self.keys.solution, zenoh.handlers.FifoChannel(_REPLY_CAPACITY)
            )
        self._errors = self.session.declare_subscriber(
            self.keys.error, zenoh.handlers.FifoChannel(_REPLY_CAPACITY)
        )
        # BLOCK: a benchmark must not lose its own targets in a starved transmit queue.
        self._publisher = self.session.declare_publisher(
            self.keys.target,
            express=True,
            congestion_control=zenoh.CongestionControl.BLOCK,
            encoding=encoding.TARGET,
        )
        self._thread: threading.Thread | None = None
        if receive == "thread":
            self._thread = threading.Thread(target=self._receive, name="bench-rx", daemon=True)
            self._thread.start()

    def _receive(self) -> None:
        assert self._solutions is not None  # the thread is started in mode "thread" only
        recv, store = self._solutions.recv, self._raw.append
        while True:
            try:
                sample = recv()
            except zenoh.ZError:  # the session closed: the run is over
                return
            store((_mono(), sample.payload.to_bytes()))

    def poll_replies(self, count: int, until_ns: int) -> None:
        """Busy-polls until ``count`` solutions arrived in total or ``until_ns`` (monotonic) passed.

        Raises:
            BenchError: the client stamps its replies in a callback (mode "callback").
        """
        if self._solutions is None:
            raise BenchError('poll_replies reads the reply channel: create the client with receive="poll"')
        try_recv, store, raw = self._solutions.try_recv, self._raw.append, self._raw
        while len(raw) < count:
            sample = try_recv()
            now = _mono()
            if sample is not None:
                store((now, sample.payload.to_bytes()))
            elif now >= until_ns:
                return

    def wait_alive(self, timeout_s: float, still_running=lambda: True) -> bool:
        """Waits for the server's liveliness token; False on timeout or when it died."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and still_running():
            sample = self._alive.try_recv()
            if sample is not None and sample.kind == zenoh.SampleKind.PUT:
                return True
            time.sleep(0.01)
        return False

    def send(self, sequence: int, pose: Pose) -> int:
        """Publishes one target; returns its client send time, ns."""
        now = _mono()
        self._publisher.put(encode_target(self.robot_id, sequence, pose, now, self.client_id))
        return now

    def put_raw(self, payload: bytes) -> None:
        """Publishes arbitrary bytes on the target key (bad-input checks)."""
        self._publisher.put(payload)

    def replies_so_far(self) -> int:
        """Solutions received so far."""
        return len(self._raw)

    def wait_replies(self, count: int, timeout_s: float) -> bool:
        """Waits until ``count`` solutions arrived in total; False on timeout."""
        if self._thread is None and not self._callback:
            self.poll_replies(count, _mono() + int(timeout_s * 1e9))
            return len(self._raw) >= count
        deadline = time.monotonic() + timeout_s
        while len(self._raw) < count and time.monotonic() < deadline:
            time.sleep(0.0005)
        return len(self._raw) >= count

    def close(self) -> Received:
        """Drains the errors, closes the session, ends the receiver thread, decodes everything."""
        errors = []
        sample = self._errors.try_recv()
        while sample is not None:
            errors.append(sample.payload.to_bytes())
            sample = self._errors.try_recv()
        if self._thread is None and not self._callback:
            self.poll_replies(1 << 62, _mono())  # what is already queued
        self.session.close()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        out = Received()
        for stamp, data in self._raw:
            try:
                solution = decode_solution(data)
            except Exception:  # counted: a benchmark reports bad replies rather than dying
                out.undecodable += 1
                continue
            if solution.client_id == self.client_id:  # another client's answer is not ours
                out.solutions.append((stamp, solution))
        for data in errors:
            try:
                error = decode_error_reply(data)
            except Exception:
                out.undecodable += 1
                continue
            if error.client_id in (self.client_id, ""):
                out.errors.append(error)
        return out
