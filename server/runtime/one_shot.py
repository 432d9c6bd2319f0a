"""One-shot solve queries: the exact answer for one pose, searched like a far jump, a few starts per tick.

A solve query asks what the robot's solver answers for a pose, from the configuration the robot
holds, without moving anything. Its answer must not depend on the machine: every budget here is a
count of model evaluations, never a time. The search is the one a far streamed target gets
(core/search.py: the warm start, then starts turned about the base axis and seeded random ones),
and it is anytime, so the query server runs it one start at a time at the loop's ticks, within the
tick's query budget; a slow machine answers the same, only some ticks later.

Not thread-safe: one per robot, used from the loop's thread.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from pdqik.proto.codec import DecodedTarget
from pdqik.proto.errors import ProtocolError
from pdqik.proto.status import WireStatus
from pdqik.server.core.result import IkResult, SolveStatus
from pdqik.server.core.robot import RobotModel
from pdqik.server.core.search import Search
from pdqik.server.core.solver import IkSolver, SolverOptions
from pdqik.server.runtime.answer import (
    beyond_reach_mm,
    expired_message,
    held_row,
    rejected_pose_error,
    solve_message,
    solve_wire_status,
)
from pdqik.server.runtime.compiled_wire import WireCodec

_mono = time.monotonic_ns
#: Model evaluations one attempt of a query may spend (its first solve, or one start of its
#: search): about what a far jump's restoration and polish need (60-100 on the paper's robots),
#: with room; it bounds the work of one tick.
QUERY_START_EVALUATIONS = 300
#: Further starts a query's search may try (the solver's default restarts).
QUERY_RESTARTS = SolverOptions().restarts
#: Model evaluations of a whole query, its first solve and every start.
QUERY_EVALUATIONS = (QUERY_RESTARTS + 3) * QUERY_START_EVALUATIONS

#: Called with the ProtocolError of a target the solver refused (the robot's error key).
Reject = Callable[[ProtocolError], object]


def query_solver(robot: RobotModel, build=None) -> IkSolver:
    """The solver a robot's solve queries run on (its own warm start: the stream's stays)."""
    return IkSolver(robot, SolverOptions(max_evaluations=QUERY_START_EVALUATIONS), build=build)


class OneShotSearch:
    """The search for one pose from one configuration, advanced a start at a time.

    Args:
        solver: A query solver (query_solver); its warm start is set here.
        pose: The target pose.
        configuration: The configuration to start from and stay near (what the robot holds).
    """

    def __init__(self, solver: IkSolver, pose, configuration: tuple[float, ...]) -> None:
        self.solver = solver
        solver.reset(configuration)
        self.code = solver.solve_raw(pose)
        self._search: Search | None = None
        if SolveStatus.OK < self.code < SolveStatus.INVALID_NUMBER and QUERY_RESTARTS:
            self._search = Search(
                solver,
                configuration,
                restarts=QUERY_RESTARTS,
                budget_evaluations=QUERY_EVALUATIONS,
                start_evaluations=QUERY_START_EVALUATIONS,
            )

    @property
    def done(self) -> bool:
        """True once the answer is in the solver's output buffer (``code`` is its status)."""
        return self._search is None

    def advance(self, max_starts: int = 1) -> bool:
        """Tries up to ``max_starts`` more starts; returns ``done``."""
        search = self._search
        if search is not None and search.run(max_starts):
            self.code = search.finish()
            self._search = None
        return self._search is None

    def result(self) -> IkResult:
        """The answer (valid until the solver's next solve)."""
        return self.solver.result_of(self.code)


class _Query:
    """One solve query taken up: its target, when it came and went, the compute it cost."""

    __slots__ = ("compute_ns", "job", "receive_ns", "taken_ns", "target")

    def __init__(self, target: DecodedTarget, receive_ns: int, taken_ns: int) -> None:
        self.target, self.receive_ns, self.taken_ns = target, receive_ns, taken_ns
        self.compute_ns = 0
        self.job: OneShotSearch | None = None


class OneShot:
    """The solve query in progress for one robot, and its Solution once done.

    Args:
        robot: The robot.
        codec: The robot's wire codec (the query's Solution is written like a streamed one).
        held: Returns the configuration the robot holds now (the stream's last sent).
        reject: Publishes the ErrorReply of a target the solver refused.
        build: The robot's compiled library (shared with the stream's solver).
    """

    def __init__(
        self,
        robot: RobotModel,
        codec: WireCodec,
        held: Callable[[], tuple[float, ...]],
        reject: Reject,
        build=None,
    ) -> None:
        self._reach_mm = robot.total_length_mm
        self.solver = query_solver(robot, build)
        self._codec, self._held, self._reject = codec, held, reject
        self._query: _Query | None = None  # the one whose search is under way

    @property
    def busy(self) -> bool:
        """True while a query's search is under way."""
        return self._query is not None

    def begin(self, target: DecodedTarget, receive_ns: int) -> bytes | None:
        """Takes up a query's target: its Solution when it is answered at once (EXPIRED, or the
        first solve settled it), else None (``step`` goes on with it). A pose the solver refuses
        is rejected through ``reject`` and answered with None, nothing under way."""
        now = _mono()
        query = _Query(target, receive_ns, now)
        max_age_ns = round(target.max_age_ms * 1e6)
        if max_age_ns and now - receive_ns > max_age_ns:
            row = held_row(self.solver, self._held())
            message = expired_message(target.sequence, now - receive_ns, max_age_ns)
            return self._encode(query, row, WireStatus.EXPIRED, WireStatus.UNSPECIFIED, message)
        job = query.job = OneShotSearch(self.solver, target.pose, self._held())
        query.compute_ns = _mono() - now
        if job.code >= SolveStatus.INVALID_NUMBER:
            self._reject(rejected_pose_error(target, job.code))
            return None
        if job.done:
            return self._solution(query, job)
        self._query = query
        return None

    def step(self, end_ns: int) -> bytes | None:
        """Runs starts of the query under way until ``end_ns`` (at least one); its Solution when
        the search is done, else None."""
        query = self._query
        if query is None or query.job is None:
            return None
        job, t0 = query.job, _mono()
        while not job.advance(1) and _mono() < end_ns:
            pass
        query.compute_ns += _mono() - t0
        if not job.done:
            return None
        self._query = None
        return self._solution(query, job)

    def _solution(self, query: _Query, job: OneShotSearch) -> bytes:
        status = solve_wire_status(job.code)
        message = ""
        if status != WireStatus.OK:
            beyond = beyond_reach_mm(query.target.pose.position_mm, self._reach_mm)
            message = solve_message(job.result(), beyond)
        return self._encode(query, job.solver.raw_output(), status, status, message)

    def _encode(
        self, query: _Query, row, status: WireStatus, solve_status: WireStatus, message: str
    ) -> bytes:
        """The query's Solution: no deadline (0), its age the wait before it was taken up."""
        target = query.target
        header = (
            query.receive_ns,
            _mono(),
            status,
            solve_status,
            query.compute_ns / 1000.0,
            0.0,
            (query.taken_ns - query.receive_ns) / 1000.0,
            target.max_age_ms,
        )
        return self._codec.encode_solution(row, target, header, (), message)
