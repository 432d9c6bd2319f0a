"""What answering one target produced: the typed record that the responder's hook (the live
viewer's relay) receives and that replaces the positional tuples of earlier versions.

It is a NamedTuple, immutable and without a ``__dict__``: building one costs about 0.3 us on
the development machine where a frozen slotted dataclass costs about 1 us, and the responder
builds one per answered target on the loop's thread.
"""

from __future__ import annotations

import ctypes
from enum import IntEnum
from typing import NamedTuple

from pdqik.proto.codec import DecodedTarget
from pdqik.proto.status import WireStatus
from pdqik.server.core.result import IkResult, SolveStatus


class MissCause(IntEnum):
    """Why a target missed its deadline (NONE = it did not)."""

    NONE = 0
    GC = 1
    SOLVER = 2
    SCHEDULING = 3


class Answer(NamedTuple):
    """One target answered with a Solution.

    Attributes:
        target: The target answered.
        payload: The serialized Solution.
        status: The wire status sent to the client.
        solve_status: The solver's own outcome, as a wire status.
        cause: Why it missed its deadline (MissCause.NONE when it did not).
        code: The status code (SolveStatus value) of the configuration sent.
        row: The output row that was encoded (the configuration sent, its tip and errors;
            layout.OUTPUT_FIELDS); a reused buffer, valid until the robot's next answer.
        solve_ns: Solver wall time, ns.
        send_ns: The Solution's server send stamp (monotonic clock), ns.
        receive_to_publish_ns: Receipt of the target to the return of its publish, ns (0 when
            not published: a query's answer, or before the publish).
    """

    target: DecodedTarget
    payload: bytes
    status: WireStatus
    solve_status: WireStatus
    cause: MissCause
    code: int
    row: ctypes.Array
    solve_ns: int
    send_ns: int
    receive_to_publish_ns: int = 0

    @property
    def missed(self) -> bool:
        """True when the answer missed its deadline."""
        return self.cause != MissCause.NONE

    def result(self) -> IkResult:
        """The IkResult of what was sent, read from its row (call before the robot's next answer)."""
        return IkResult(SolveStatus(self.code), tuple(self.row))


class AnswerFacts:
    """What the last solve established, kept in one reused object so that the hot path builds an
    Answer only when someone needs it (the viewer's hook, a miss, a query)."""

    __slots__ = ("cause", "code", "row", "send_ns", "solve_ns", "solve_status", "status")

    def __init__(self, row: ctypes.Array) -> None:
        self.status = self.solve_status = WireStatus.UNSPECIFIED
        self.cause = MissCause.NONE
        self.code = self.solve_ns = self.send_ns = 0
        self.row = row

    def answer(self, target: DecodedTarget, payload: bytes, receive_to_publish_ns: int) -> Answer:
        """The Answer of the last solve of ``target``."""
        return Answer(
            target,
            payload,
            self.status,
            self.solve_status,
            self.cause,
            self.code,
            self.row,
            self.solve_ns,
            self.send_ns,
            receive_to_publish_ns,
        )


def miss_cause(gc_ran: bool, wait_ns: int, solve_ns: int, cpu_ns: int, deadline_ns: int) -> MissCause:
    """Why a late answer was late (see the module docstring).

    Args:
        gc_ran: The collector ran between receipt and send.
        wait_ns: The target's origin to the start of the solve, ns.
        solve_ns: The solve's wall time, ns.
        cpu_ns: The solve's CPU time, ns.
        deadline_ns: The budget, ns.
    """
    if gc_ran:
        return MissCause.GC
    if wait_ns > deadline_ns:  # late before its solve: queued or not running
        return MissCause.SCHEDULING
    if wait_ns + solve_ns <= deadline_ns:  # on time after its solve: held up afterwards
        return MissCause.SCHEDULING
    return MissCause.SOLVER if 2 * cpu_ns >= solve_ns else MissCause.SCHEDULING
