"""What answering one target produced: the typed record that the responder's hook (the live
viewer's relay) receives and that replaces the positional tuples of earlier versions.

It is a NamedTuple, immutable and without a ``__dict__``: building one costs about 0.3 us on
the development machine where a frozen slotted dataclass costs about 1 us, and the responder
builds one per answered target on the loop's thread.
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

from pdqik.proto.codec import DecodedTarget
from pdqik.proto.status import WireStatus
from pdqik.server.core.solver import IkResult, IkSolver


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
        code: The solver's status code (SolveStatus value).
        solver: The solver whose output buffer holds the result; valid until its next solve.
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
    solver: IkSolver
    solve_ns: int
    send_ns: int
    receive_to_publish_ns: int = 0

    @property
    def missed(self) -> bool:
        """True when the answer missed its deadline."""
        return self.cause != MissCause.NONE

    def result(self) -> IkResult:
        """The solve's IkResult, read from the solver's output buffer (call before its next solve)."""
        return self.solver.result_of(self.code)
