"""What a robot is sent for a stream of targets: the exact answer, searched for when it is far, on
the branch nearest to what was sent, and then moved towards within the motion limits.

One Tracker per robot, fed every target in order (the server's responder is its user; a library
user steering a robot in-process can be one too):

    tracker = Tracker(IkSolver(robot))
    answer = tracker.answer(target, dt_s=0.001)   # target: 7 numbers or a Pose
    answer.status, answer.configuration()          # what to send now, and what it means

Each answer goes through four stages:

1. **Solve** (IkSolver.solve_raw) from the previous goal: path steps and most jumps end here.
2. **Search** (core/search.py) when that fails: a bounded number of further starts per answer; a
   search that has not finished is continued at the next answers (retargeted to the newest
   target), and meanwhile the robot holds where it is (status SEARCHING). A search that ends
   without a solution leaves the best effort as the goal; targets near that one are then followed
   by local best effort only, so a held or slowly moving unreachable target never re-runs the
   search (and never drifts between equally good best efforts).
3. **Branch**: when a solution is found after a non-OK episode, or lies far from what was sent, the
   solution nearest to what was sent is chosen among those the search finds (nearest = the
   smallest largest cable travel, which is what the actuators have to move).
4. **Limit** (core/motion.py): the configuration sent moves from the previous one towards the
   goal within the robot's cable and bending speeds (status LIMITED until it arrives).

The statuses say what the configuration sent is: OK only when it meets the tolerance for the
target; LIMITED and SEARCHING report its own tip errors (the output row is evaluated on it).
"""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass
from enum import IntEnum
from typing import NamedTuple

import numpy as np

from pdqik.proto.pose import Pose
from pdqik.server.core.codegen import BuildInfo
from pdqik.server.core.errors import SolverOptionsError
from pdqik.server.core.layout import LIMIT_INFO, OUTPUT_EXTRA, OUTPUT_OFFSET, TRACK_STATE
from pdqik.server.core.motion import DEFAULT_MAX_DT_S
from pdqik.server.core.result import IkResult, SolveStatus
from pdqik.server.core.robot import RobotModel
from pdqik.server.core.search import Search
from pdqik.server.core.solver import IkSolver, SolverOptions

_STATUS = OUTPUT_OFFSET["status"]
_DT, _RESERVE, _LAST_GAP = (TRACK_STATE.index(n) for n in ("dt_s", "reserve_s", "last_gap_s"))
_ITER, _SOURCE = OUTPUT_OFFSET["iterations"], OUTPUT_OFFSET["source"]


#: The longest stream period whose answers may each spend their whole gap moving the robot, s
#: (a 10 Hz stream): see TrackerOptions.max_dt_s.
MAX_PERIOD_S = 0.1
#: Shares of an answer's deadline for the solve and for the search (the rest is the loop's).
SOLVE_SHARE_OF_DEADLINE = 0.4
SEARCH_SHARE_OF_DEADLINE = 0.3
#: Enough for any path step (2-3 evaluations) and most jumps.
MIN_EVALUATIONS = 30
#: The reference cost of one model evaluation inside a solve (model, Jacobian and step), per
#: section, ns: about what the 2-vCPU development machine takes (0.9, 1.1 and 2.7 us for 3, 6 and
#: 12 sections). A fixed figure, never measured at start-up: the budgets below are counts, so the
#: same targets get the same answers on any machine (a slower one answers later).
REFERENCE_EVALUATION_NS_PER_SECTION = 250.0


def streaming_budgets(n_sections: int, deadline_ns: int) -> tuple[int, int]:
    """(solve, search) model evaluations per answer: their shares of ``deadline_ns`` at the
    reference cost of an evaluation (REFERENCE_EVALUATION_NS_PER_SECTION), at least MIN_EVALUATIONS.

    Args:
        n_sections: The robot's sections.
        deadline_ns: The server's budget per answer, ns.
    """
    cost = REFERENCE_EVALUATION_NS_PER_SECTION * max(1, n_sections)
    return (
        max(MIN_EVALUATIONS, int(SOLVE_SHARE_OF_DEADLINE * deadline_ns / cost)),
        max(MIN_EVALUATIONS, int(SEARCH_SHARE_OF_DEADLINE * deadline_ns / cost)),
    )


def streaming_tracker(
    robot: RobotModel, deadline_ns: int, build: BuildInfo | None = None, limited: bool = True
) -> Tracker:
    """The tracker a server runs for ``robot``: its solve and search budgets fit ``deadline_ns``
    (streaming_budgets: evaluation counts, the same on every machine)."""
    solve, search = streaming_budgets(robot.n_sections, deadline_ns)
    solver = IkSolver(robot, SolverOptions(max_evaluations=solve), build=build)
    return Tracker(solver, TrackerOptions(search_evaluations_per_answer=search), limited=limited)


class Motion(IntEnum):
    """What the configuration sent is doing (the server's wire status follows it)."""

    ARRIVED = 0  # the configuration sent is the goal (its status is the solver's)
    LIMITED = 1  # on its way to the goal at the motion limits
    SEARCHING = 2  # holding while the search for a far target goes on


# looked up once: the hot path's values
_ARRIVED = Motion.ARRIVED
_OK, _INVALID = int(SolveStatus.OK), int(SolveStatus.INVALID_NUMBER)


@dataclass(frozen=True, slots=True)
class TrackerOptions:
    """How a Tracker spends its time.

    Attributes:
        search_starts_per_answer: Search starts tried per answer while a search runs.
        search_evaluations_per_answer: Model evaluations the search may spend per answer, on
            top of the solve's own budget (SolverOptions.max_evaluations); 0 = no limit.
        branch_starts: Further starts tried, after a solution that ends a non-OK episode or
            that came from a jump (the restoration rather than a path step), to find the one
            nearest to what was sent (the least cable travel).
        research_distance_mm: An unreachable target farther than this (position, or L times
            the rotation angle) from the one the last search ended on starts a new search, mm.
        max_dt_s: The most motion time one answer may spend, s, unless the stream's own
            period is longer. Each answer may move the robot as far as the limits allow in the
            time since the previous answer plus what earlier answers left unused, at most
            max(max_dt_s, the gap before the previous answer, at most MAX_PERIOD_S): answers
            that arrive close together after a longer gap (jitter) keep the robot's full speed,
            a slower stream (100 Hz) moves it at full speed too, over any span of time the
            motion stays within the limits times (the span + that cap), and a long pause never
            grants a jump.
    """

    search_starts_per_answer: int = 2
    search_evaluations_per_answer: int = 0
    branch_starts: int = 6
    research_distance_mm: float = 2.0
    max_dt_s: float = 4 * DEFAULT_MAX_DT_S

    def __post_init__(self) -> None:
        for name, high in (
            ("search_starts_per_answer", 1000),
            ("branch_starts", 1000),
            ("search_evaluations_per_answer", 10_000_000),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= high:
                raise SolverOptionsError(f"{name} = {v!r}, allowed an integer in [0, {high}]")
        for name in ("research_distance_mm", "max_dt_s"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 < v < math.inf:
                raise SolverOptionsError(f"{name} = {v!r}, allowed a finite number > 0")


class TrackedAnswer(NamedTuple):
    """One answer: what to send and what it is.

    Attributes:
        code: Status of the configuration sent (a SolveStatus value; OK only when it meets the
            tolerance).
        solve_code: The solver's status for the goal (the exact answer).
        motion: ARRIVED, LIMITED or SEARCHING.
        row: The output row of the configuration sent (layout.OUTPUT_FIELDS): what the wire
            codec encodes; valid until the next answer.
    """

    code: int
    solve_code: int
    motion: Motion
    row: ctypes.Array


class Tracker:
    """The stream semantics for one robot: solve, search, branch, limit.

    Args:
        solver: The robot's solver (its warm start becomes the tracker's goal).
        options: How the tracker spends its time.
        limited: False sends the goal as it is (no motion limits: for benchmarks and tests).
    """

    def __init__(self, solver: IkSolver, options: TrackerOptions | None = None, limited: bool = True) -> None:
        self.solver = solver
        self.options = options or TrackerOptions()
        self.limited = limited
        nx = self.nx = solver.nx
        lib = solver.library
        motion = solver.robot.motion
        self._state = (ctypes.c_double * len(TRACK_STATE))()
        for name, value in (
            ("cable_mm_s", motion.max_cable_speed_mm_s),
            ("bending_rad_s", motion.max_bending_speed_rad_s),
            ("max_dt_s", self.options.max_dt_s),
            ("max_period_s", MAX_PERIOD_S),
        ):
            self._state[TRACK_STATE.index(name)] = value
        self._info = (ctypes.c_double * len(LIMIT_INFO))()
        self._published = (ctypes.c_double * nx)(*solver.configuration)
        self._row = (ctypes.c_double * (nx + OUTPUT_EXTRA))()
        self._track = lib.pdq_track_step
        self._track.argtypes = [ctypes.c_void_p] * 4
        self._track.restype = ctypes.c_double
        self._hold = lib.pdq_track_hold
        self._hold.argtypes = [ctypes.c_void_p]
        self._hold.restype = None
        self._evaluate = lib.pdq_evaluate
        self._evaluate.argtypes = [ctypes.c_void_p] * 4
        self._evaluate.restype = ctypes.c_int
        out = solver.raw_output()
        self._track_args = tuple(ctypes.addressof(b) for b in (self._state, self._published, out, self._info))
        self._eval_args = (
            solver.parameters_address,
            solver.target_address,
            ctypes.addressof(self._published),
            ctypes.addressof(self._row),
        )
        self._cables = _cable_matrix(solver)
        self._search: Search | None = None
        self._gave_up_at: np.ndarray | None = None  # the target the last exhausted search ended on
        self._episode = False  # the last answer was not OK

    # -- state -------------------------------------------------------------------------------
    @property
    def published(self) -> tuple[float, ...]:
        """The configuration sent last, flat (theta_1, phi_1, ...), rad."""
        return tuple(self._published)

    def reset(self, configuration: tuple[float, ...] | None = None) -> None:
        """Starts afresh from a configuration (the solver's warm start and what was sent)."""
        self.solver.reset(configuration)
        self._published[:] = list(self.solver.configuration)
        self._search, self._gave_up_at, self._episode = None, None, False
        self._state[_RESERVE] = self._state[_LAST_GAP] = 0.0

    # -- the stream --------------------------------------------------------------------------
    def answer(
        self, target: Pose | tuple[float, ...] | np.ndarray, dt_s: float | None = None
    ) -> TrackedAnswer:
        """The configuration to send ``dt_s`` after the previous one (see TrackerOptions.max_dt_s).

        Raises:
            pdqik.server.core.errors.InvalidPoseError: the target does not have the shape of a pose.
        """
        solver = self.solver
        code = solver.solve_raw(target)
        if code >= _INVALID:
            return TrackedAnswer(code, code, _ARRIVED, solver.raw_output())
        if self._search is not None:
            self._search.retarget()
        elif code == _OK:
            self._gave_up_at = None
            if self._episode or solver.raw_output()[self.nx + _SOURCE] != 0.0:
                self._search = self._new_search(collect=self.options.branch_starts)  # nearest branch?
        elif self._gave_up_at is None or self._moved_far(solver.last_target()):
            self._search = self._new_search(collect=self.options.branch_starts)
        if self._search is not None:
            opts = self.options
            done = self._search.run(opts.search_starts_per_answer, opts.search_evaluations_per_answer)
            code = self._search.finish()
            if not done:  # hold what was sent while the search goes on (its time is kept)
                self._state[_DT] = -1.0 if dt_s is None else dt_s
                self._hold(self._track_args[0])
                return self._report(SolveStatus.NOT_CONVERGED, Motion.SEARCHING)
            if not self._search.found:
                self._gave_up_at = solver.last_target()
            self._search = None
        self._episode = code != _OK
        return self._step(code, dt_s)

    # -- stages ------------------------------------------------------------------------------
    def _new_search(self, collect: int) -> Search:
        """A search from what was sent, keeping the solution nearest to it."""
        nx = self.nx
        return Search(
            self.solver,
            self.published,
            budget_evaluations=0,
            collect=collect,
            distance=lambda row: self._cable_travel(row[:nx]),
        )

    def _moved_far(self, target: np.ndarray) -> bool:
        """True when target is far from the one the last search gave up on."""
        assert self._gave_up_at is not None  # internal: called only once a search gave up
        length = self.solver.robot.total_length_mm
        dp = float(np.linalg.norm(target[:3] - self._gave_up_at[:3]))
        angle = 2.0 * math.acos(min(1.0, abs(float(np.dot(target[3:], self._gave_up_at[3:])))))
        return max(dp, length * angle) > self.options.research_distance_mm

    def _step(self, code: int, dt_s: float | None) -> TrackedAnswer:
        """Moves what is sent towards the goal (the solver's output) within the limits."""
        solver = self.solver
        if not self.limited:
            ctypes.memmove(self._published, solver.raw_output(), 8 * self.nx)
            return TrackedAnswer(code, code, Motion.ARRIVED, solver.raw_output())
        self._state[_DT] = -1.0 if dt_s is None else dt_s
        if self._track(*self._track_args) >= 1.0:  # moved within the limits (pdq_motion.c)
            return TrackedAnswer(code, code, _ARRIVED, solver.raw_output())
        return self._report(code, Motion.LIMITED)

    @property
    def reserve_s(self) -> float:
        """Motion time granted to earlier answers and not used, s (see TrackerOptions.max_dt_s)."""
        return self._state[_RESERVE]

    def _report(self, solve_code: int, motion: Motion) -> TrackedAnswer:
        """The answer for a configuration sent that is not the goal: its own row and status."""
        code = self._evaluate(*self._eval_args)
        self._row[self.nx + OUTPUT_OFFSET["iterations"]] = self.solver.raw_output()[
            self.nx + OUTPUT_OFFSET["iterations"]
        ]
        return TrackedAnswer(code, solve_code, motion, self._row)

    def _cable_travel(self, configuration) -> float:
        """The largest cable displacement between a configuration and what was sent, mm."""
        a, b = np.asarray(configuration, dtype=float), np.asarray(self._published, dtype=float)
        delta = _bending(a) - _bending(b)
        return float(np.max(np.abs(self._cables @ delta))) if delta.size else 0.0

    def result(self, answer: TrackedAnswer) -> IkResult:
        """The IkResult view of an answer's row (valid until the next answer)."""
        return IkResult(SolveStatus(answer.code), tuple(answer.row))


def _bending(x: np.ndarray) -> np.ndarray:
    """Bending vectors (theta cos phi, theta sin phi) per section, flattened (2n,)."""
    out = np.empty_like(x)
    out[0::2] = x[0::2] * np.cos(x[1::2])
    out[1::2] = x[0::2] * np.sin(x[1::2])
    return out


def _cable_matrix(solver: IkSolver) -> np.ndarray:
    """M with M @ bending = every cable's displacement (server/core/tendons.py), mm."""
    rows = []
    sections = solver.robot.sections
    for i, section in enumerate(sections):
        for sigma in section.tendons.cable_angles_rad():
            row = np.zeros(2 * len(sections))
            for k in range(i + 1):
                row[2 * k] = section.tendons.radius_mm * math.cos(sigma)
                row[2 * k + 1] = section.tendons.radius_mm * math.sin(sigma)
            rows.append(row)
    return np.array(rows) if rows else np.zeros((0, 2 * len(sections)))
