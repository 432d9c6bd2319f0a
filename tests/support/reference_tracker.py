"""The Tracker's stages written out in Python, from the solver's primitives: the reference that
the compiled answer (core/csrc/pdq_track.c, called by Tracker.answer) is checked against.

It is the Tracker as it was before its hot path moved into C: every decision (continue a search,
start one for a jump, an episode's end or an unsolved target, leave a held unreachable target
alone) is taken here in Python; the solve, the search, the motion step and the evaluation of
what is sent are the same compiled primitives, so the two must agree bit for bit.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np

from pdqik.server.core.layout import LIMIT_INFO, OUTPUT_EXTRA, OUTPUT_OFFSET, TRACK_OFFSET
from pdqik.server.core.result import SolveStatus
from pdqik.server.core.search import Search
from pdqik.server.core.solver import IkSolver
from pdqik.server.core.tendons import bending_vectors, cable_matrix
from pdqik.server.core.tracker import Motion, TrackerOptions, track_state

_OK, _INVALID = int(SolveStatus.OK), int(SolveStatus.INVALID_NUMBER)
_SOURCE, _ITER = OUTPUT_OFFSET["source"], OUTPUT_OFFSET["iterations"]


class ReferenceTracker:
    """Tracker.answer's semantics in Python (see the module docstring)."""

    def __init__(self, solver: IkSolver, options: TrackerOptions | None = None) -> None:
        self.solver, self.options = solver, options or TrackerOptions()
        nx = self.nx = solver.nx
        self._state = track_state(solver.robot.motion, self.options)  # only its motion part is used
        self._info = (ctypes.c_double * len(LIMIT_INFO))()
        self._sent = (ctypes.c_double * nx)(*solver.configuration)
        self._row = (ctypes.c_double * (nx + OUTPUT_EXTRA))()
        self._cables = cable_matrix(solver.robot)
        self._search: Search | None = None
        self._gave_up_at: np.ndarray | None = None
        self._episode = False

    @property
    def published(self) -> tuple[float, ...]:
        return tuple(self._sent)

    def answer(self, target, dt_s: float | None) -> tuple[int, int, Motion, tuple[float, ...]]:
        """(code, solve code, motion, the row of what is sent)."""
        solver = self.solver
        code = solver.solve_raw(target)
        if code >= _INVALID:
            return code, code, Motion.ARRIVED, tuple(solver.raw_output())
        if self._search is not None:
            self._search.retarget()
        elif code == _OK:
            self._gave_up_at = None
            if self._episode or solver.raw_output()[self.nx + _SOURCE] != 0.0:
                self._search = self._new_search()
        elif self._gave_up_at is None or self._moved_far(solver.last_target()):
            self._search = self._new_search()
        if self._search is not None:
            opts = self.options
            done = self._search.run(opts.search_starts_per_answer, opts.search_evaluations_per_answer)
            code = self._search.finish()
            if not done:
                self._state[TRACK_OFFSET["dt_s"]] = -1.0 if dt_s is None else dt_s
                solver.track_hold(self._state)
                return self._report(SolveStatus.NOT_CONVERGED, Motion.SEARCHING)
            if not self._search.found:
                self._gave_up_at = solver.last_target()
            self._search = None
        self._episode = code != _OK
        self._state[TRACK_OFFSET["dt_s"]] = -1.0 if dt_s is None else dt_s
        if solver.track_step(self._state, self._sent, self._info) >= 1.0:
            return code, code, Motion.ARRIVED, tuple(solver.raw_output())
        return self._report(code, Motion.LIMITED)

    def _report(self, solve_code: int, motion: Motion) -> tuple[int, int, Motion, tuple[float, ...]]:
        code = self.solver.evaluate(self._sent, self._row)
        self._row[self.nx + _ITER] = self.solver.raw_output()[self.nx + _ITER]
        return code, int(solve_code), motion, tuple(self._row)

    def _new_search(self) -> Search:
        nx = self.nx
        return Search(
            self.solver,
            self.published,
            budget_evaluations=0,
            collect=self.options.branch_starts,
            distance=lambda row: self._travel(row[:nx]),
        )

    def _travel(self, configuration) -> float:
        delta = bending_vectors(configuration) - bending_vectors(self.published)
        return float(np.max(np.abs(self._cables @ delta))) if self._cables.size else 0.0

    def _moved_far(self, target: np.ndarray) -> bool:
        assert self._gave_up_at is not None  # called only once a search gave up
        length = self.solver.robot.total_length_mm
        dp = float(np.linalg.norm(target[:3] - self._gave_up_at[:3]))
        angle = 2.0 * math.acos(min(1.0, abs(float(np.dot(target[3:], self._gave_up_at[3:])))))
        return max(dp, length * angle) > self.options.research_distance_mm
