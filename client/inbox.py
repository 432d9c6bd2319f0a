"""What a client receives on Zenoh's threads: its own solutions and errors, the status, counted.

Every sample is checked for its encoding (``application/protobuf`` with the expected message
name) before it is decoded; a mismatch is counted and ignored. Of the Solutions and
ErrorReplies on the robot's keys only those carrying this client's id are this client's: the
others (another client of the same robot) are counted and ignored. Each of this client's
answers writes the fate of its target into the ledger (answered, superseded, rejected).

The callbacks run on Zenoh's threads; everything they write is guarded (the ledger and the
round-trip statistics by their locks, the counters by this inbox's lock).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import zenoh

from pdqik.client.errors import ProtocolMismatchError, ServerBusyError, ServerRejectedError
from pdqik.client.ledger import ANSWERED, REJECTED, SUPERSEDED, SequenceLedger
from pdqik.client.solution import Solution
from pdqik.client.timing import RoundTripStats
from pdqik.proto import encoding
from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.codec import decode_error_reply
from pdqik.proto.errors import ProtocolError
from pdqik.proto.messages import decode_server_status, decode_solution
from pdqik.proto.status import WireStatus


def rejected(err: pb.ErrorReply) -> ServerRejectedError:
    """The exception value of an ErrorReply (its status, message and sequence)."""
    seq = err.sequence if err.HasField("sequence") else None
    try:
        name = WireStatus(err.status).name
    except ValueError:
        name = f"{err.status} (unknown to this client)"
    kind = ServerBusyError if err.status == WireStatus.BUSY else ServerRejectedError
    return kind(
        f"server rejected the request (status {name}): {err.message}", status=err.status, sequence=seq
    )


class Inbox:
    """The receiving half of a RobotClient.

    Args:
        client_id: This client's id.
        ledger: Where the fates of its targets go.
        on_solution: Told of each of its solutions (Zenoh's thread), or None.
        on_status: Told of each ServerStatus, or None.

    Attributes:
        round_trips: Round trips of every answered target (whole run).
        counts: solutions, errors, deadline_missed, expired, not_ok, others (answers to
            another client), wrong_encoding, undecodable.
    """

    def __init__(
        self,
        client_id: str,
        ledger: SequenceLedger,
        on_solution: Callable[[Solution], None] | None = None,
        on_status: Callable[[pb.ServerStatus], None] | None = None,
    ) -> None:
        self.client_id = client_id
        self.ledger = ledger
        self.round_trips = RoundTripStats()
        self._on_solution, self._on_status = on_solution, on_status
        self._lock = threading.Lock()
        self.counts = dict.fromkeys(
            (
                "solutions",
                "errors",
                "deadline_missed",
                "expired",
                "not_ok",
                "others",
                "wrong_encoding",
                "undecodable",
            ),
            0,
        )
        self.latest: Solution | None = None
        self.status: pb.ServerStatus | None = None
        self.last_error: ServerRejectedError | ProtocolMismatchError | None = None

    def _count(self, name: str) -> None:
        with self._lock:
            self.counts[name] += 1

    def _decoded(self, sample: zenoh.Sample, expected: zenoh.Encoding, decode: Callable, what: str):
        """The sample's message when its encoding is ``expected`` and it decodes, else None
        (counted; an undecodable one also becomes last_error)."""
        if not encoding.matches(sample.encoding, expected):
            self._count("wrong_encoding")
            return None
        try:
            return decode(sample.payload.to_bytes())
        except ProtocolError as exc:
            self._count("undecodable")
            self.last_error = ProtocolMismatchError(f"undecodable {what} on {sample.key_expr}: {exc}")
            return None

    def on_solution_sample(self, sample: zenoh.Sample) -> None:
        """Callback of the solution subscriber."""
        now = time.monotonic_ns()
        msg = self._decoded(sample, encoding.SOLUTION, decode_solution, "Solution")
        if msg is None:
            return
        if msg.client_id != self.client_id:
            self._count("others")
            return
        self.ledger.mark_all(msg.superseded_sequences, SUPERSEDED)
        self.ledger.mark(msg.sequence, ANSWERED)
        solution = Solution.from_message(msg, now)
        status = solution.status
        with self._lock:
            c = self.counts
            c["solutions"] += 1
            c["deadline_missed"] += status == WireStatus.DEADLINE_MISSED
            c["expired"] += status == WireStatus.EXPIRED
            c["not_ok"] += status != WireStatus.OK
        if solution.round_trip is not None:
            self.round_trips.add(solution.round_trip)
        self.latest = solution
        if self._on_solution is not None:
            self._on_solution(solution)

    def on_error_sample(self, sample: zenoh.Sample) -> None:
        """Callback of the error subscriber: this client's rejected targets."""
        err = self._decoded(sample, encoding.ERROR_REPLY, decode_error_reply, "ErrorReply")
        if err is None:
            return
        if err.client_id != self.client_id:
            self._count("others")
            return
        self._count("errors")
        if err.HasField("sequence"):
            self.ledger.mark(err.sequence, REJECTED)
        self.last_error = rejected(err)

    def on_status_sample(self, sample: zenoh.Sample) -> None:
        """Callback of the status subscriber."""
        status = self._decoded(sample, encoding.SERVER_STATUS, decode_server_status, "ServerStatus")
        if status is None:
            return
        self.status = status
        if self._on_status is not None:
            self._on_status(self.status)
