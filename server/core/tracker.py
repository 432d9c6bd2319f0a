"""What a robot is sent for a stream of targets: the exact answer, searched for when it is far, on
the branch nearest to what was sent, and then moved towards within the motion limits.

One Tracker per robot, fed every target in order (the server's responder is its user; a library
user steering a robot in-process can be one too):

    tracker = Tracker(IkSolver(robot))
    answer = tracker.answer(target, dt_s=0.001)   # target: 7 numbers or a Pose
    answer.code, answer.motion, tracker.published # what it is, and what to send now

Each answer goes through four stages:

1. **Solve** (IkSolver's compiled solve) from the previous goal: path steps and most jumps end here.
2. **Search** (core/search.py) when that fails: a bounded number of further starts per answer; a
   search that has not finished is continued at the next answers (retargeted to the newest
   target), and meanwhile the robot holds where it is (status SEARCHING). A search that ends
   without a solution leaves the best effort as the goal; targets near that one are then followed
   by local best effort only, so a held or slowly moving unreachable target never re-runs the
   search (and never drifts between equally good best efforts).
3. **Branch**: when a solution is found after a non-OK episode, or lies far from what was sent, the
   solution nearest to what was sent is chosen among those the search finds (nearest = the
   smallest largest cable travel, which is what the actuators have to move).
4. **Limit** (csrc/pdq_motion.c): the configuration sent moves from the previous one towards the
   goal within the robot's cable and bending speeds (status LIMITED until it arrives).

When no search is needed (every path step) the four stages are one compiled call
(IkSolver.track_answer, csrc/pdq_track.c, which also decides when the search is needed); the
search itself is Python's (``Tracker.resume``).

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
from pdqik.server.core.layout import LIMIT_INFO, OUTPUT_EXTRA, OUTPUT_OFFSET, TRACK_OFFSET, TRACK_SIZE
from pdqik.server.core.result import IkResult, result_of_row
from pdqik.server.core.robot import MotionLimits, RobotModel
from pdqik.server.core.search import Search
from pdqik.server.core.solver import IkSolver, SolverOptions
from pdqik.server.core.tendons import bending_vectors, cable_matrix

_DT, _RESERVE, _LAST_GAP = (TRACK_OFFSET[n] for n in ("dt_s", "reserve_s", "last_gap_s"))
_SEARCHING, _GAVE_UP, _TARGET = (TRACK_OFFSET[n] for n in ("searching", "gave_up", "gave_up_target"))
_FLAGS = tuple(TRACK_OFFSET[n] for n in ("episode", "searching", "gave_up", "reserve_s", "last_gap_s"))
_STATUS, _SOLVE_STATUS, _MOTION = (OUTPUT_OFFSET[n] for n in ("status", "solve_status", "motion"))
#: What track_answer returns when the answer needs the search (PDQ_TRACK_SEARCH).
_SEARCH = -1

#: The longest stream period whose answers may each spend their whole gap moving the robot, s
#: (a 10 Hz stream): see TrackerOptions.max_dt_s.
MAX_PERIOD_S = 0.1
#: The most motion time one answer may spend by default, s (TrackerOptions.max_dt_s): four periods
#: of the 1 kHz loop, so that answers jittered around their period keep the robot's full speed.
DEFAULT_MAX_DT_S = 0.004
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
    max_dt_s: float = DEFAULT_MAX_DT_S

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


def track_state(limits: MotionLimits, options: TrackerOptions, limited: bool = True) -> ctypes.Array:
    """A Tracker's state (layout.TRACK_FIELDS) at the start of a stream: the robot's motion
    limits, the options' time cap and re-search distance, nothing granted yet."""
    state = (ctypes.c_double * TRACK_SIZE)()
    for name, value in (
        ("cable_mm_s", limits.max_cable_speed_mm_s),
        ("bending_rad_s", limits.max_bending_speed_rad_s),
        ("max_dt_s", options.max_dt_s),
        ("max_period_s", MAX_PERIOD_S),
        ("limited", 1.0 if limited else 0.0),
        ("research_distance_mm", options.research_distance_mm),
    ):
        state[TRACK_OFFSET[name]] = value
    return state


class TrackedAnswer(NamedTuple):
    """One answer: what to send and what it is.

    Attributes:
        code: Status of the configuration sent (a SolveStatus value; OK only when it meets the
            tolerance).
        solve_code: The solver's status for the goal (the exact answer).
        motion: ARRIVED, LIMITED or SEARCHING.
        row: The answer's row (layout.OUTPUT_FIELDS, Tracker.row): the configuration sent, its
            tip and errors, code, solve_code and motion, what the wire codec encodes; valid until
            the next answer.
    """

    code: int
    solve_code: int
    motion: Motion
    row: ctypes.Array


class Tracker:
    """The stream semantics for one robot: solve, search, branch, limit.

    The answers that need no search (every path step) are computed in one compiled call
    (IkSolver.track_answer, csrc/pdq_track.c); the others go on here (``resume``).

    Args:
        solver: The robot's solver (its warm start becomes the tracker's goal).
        options: How the tracker spends its time.
        limited: False sends the goal as it is (no motion limits: for benchmarks and tests).

    Attributes:
        row: The row of the last answer (layout.OUTPUT_FIELDS): the configuration sent, its tip
            and errors (against its target), its status, the goal's status and the motion.
    """

    def __init__(self, solver: IkSolver, options: TrackerOptions | None = None, limited: bool = True) -> None:
        self.solver = solver
        self.options = options or TrackerOptions()
        self.limited = limited
        nx = self.nx = solver.nx
        self._state = track_state(solver.robot.motion, self.options, limited)
        self._info = (ctypes.c_double * len(LIMIT_INFO))()
        self._sent = (ctypes.c_double * nx)(*solver.configuration)
        self.row = (ctypes.c_double * (nx + OUTPUT_EXTRA))()
        self._cables = cable_matrix(solver.robot)
        self._search: Search | None = None

    # -- state -------------------------------------------------------------------------------
    @property
    def published(self) -> tuple[float, ...]:
        """The configuration sent last, flat (theta_1, phi_1, ...), rad."""
        return tuple(self._sent)

    def reset(self, configuration: tuple[float, ...] | None = None) -> None:
        """Starts afresh from a configuration (the solver's warm start and what was sent)."""
        self.solver.reset(configuration)
        self._sent[:] = list(self.solver.configuration)
        self._search = None
        for at in _FLAGS:
            self._state[at] = 0.0

    @property
    def reserve_s(self) -> float:
        """Motion time granted to earlier answers and not used, s (see TrackerOptions.max_dt_s)."""
        return self._state[_RESERVE]

    def compiled_answer(self) -> tuple[int, tuple[int, ...], int]:
        """What compiled code calls for an answer: (address of pdq_track_answer, its eight
        argument addresses, the address of this answer's dt_s in the state, s, < 0 unknown).
        The pose goes into the solver's target buffer (the second argument); a call that returns
        -1 is finished by ``resume``."""
        fn, args = self.solver.track_call(self._state, self._sent, self.row, self._info)
        return fn, args, ctypes.addressof(self._state) + 8 * _DT

    # -- the stream --------------------------------------------------------------------------
    def answer(
        self, target: Pose | tuple[float, ...] | np.ndarray, dt_s: float | None = None
    ) -> TrackedAnswer:
        """The configuration to send ``dt_s`` after the previous one (see TrackerOptions.max_dt_s).

        Raises:
            pdqik.server.core.errors.InvalidPoseError: the target does not have the shape of a pose.
        """
        solver = self.solver
        solver.load_target(target)
        self._state[_DT] = -1.0 if dt_s is None else dt_s
        code = solver.track_answer(self._state, self._sent, self.row, self._info)
        if code == _SEARCH:
            code = self.resume()
        row, nx = self.row, self.nx
        return TrackedAnswer(code, int(row[nx + _SOLVE_STATUS]), Motion(int(row[nx + _MOTION])), row)

    def resume(self) -> int:
        """Finishes an answer that the compiled step handed over (it returned -1): a bounded slice
        of the search (a new one, or the one under way retargeted to this target), then the
        motion towards what it found, or the robot holds while it goes on (SEARCHING). Returns
        the status code of what is sent (``row`` has the rest)."""
        solver, state, opts = self.solver, self._state, self.options
        if self._search is None:  # a jump, an episode's end or an unsolved target: nearest branch
            self._search = self._new_search(collect=opts.branch_starts)
            state[_SEARCHING] = 1.0
        else:
            self._search.retarget()
        done = self._search.run(opts.search_starts_per_answer, opts.search_evaluations_per_answer)
        code = self._search.finish()
        if not done:  # hold what was sent while the search goes on (its time is kept)
            return solver.track_hold_row(state, self._sent, self.row)
        if not self._search.found:
            state[_GAVE_UP] = 1.0
            state[_TARGET : _TARGET + 7] = solver.last_target().tolist()
        self._search = None
        state[_SEARCHING] = 0.0
        return solver.track_send(state, self._sent, self.row, self._info, code)

    def held_row(self) -> ctypes.Array:
        """The row of what was sent, held without a target (an EXPIRED answer): written into
        ``row`` and returned."""
        self.solver.held_row(self._sent, self.row)
        return self.row

    # -- the search --------------------------------------------------------------------------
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

    def _cable_travel(self, configuration) -> float:
        """The largest cable displacement between a configuration and what was sent, mm."""
        delta = bending_vectors(configuration) - bending_vectors(tuple(self._sent))
        return float(np.max(np.abs(self._cables @ delta))) if self._cables.size else 0.0

    def result(self, answer: TrackedAnswer) -> IkResult:
        """The IkResult view of an answer's row (valid until the next answer)."""
        return result_of_row(answer.code, tuple(answer.row))
