"""Finding a solution whenever one exists: further starts when the warm start's attempts fail.

The compiled solve (IkSolver.solve_raw: the SQP from the warm start, then the restoration and
the continuation from it) answers path steps and most jumps. What it misses is a solution in
another basin: a far jump, the other branch of a three-section robot, or the plane of a planar
S-shape turned about the base. A Search tries further starts, each restored (Levenberg-Marquardt
on the pose residual within the limits) and polished towards the reference (Eq. 11), and stops at
the first that meets the tolerance. The starts, in order:

1. the reference turned about the base Z axis by the azimuth between its tip and the target:
   turning every phi by the same angle turns the whole robot, so the shape that reached the old
   tip reaches a point at the target's azimuth;
2. when that start exists, the first seeded random configuration within the bending limits
   (uniform theta and phi);
3. the local best effort turned the same way;
4. the remaining random configurations.

Why the first random start comes before the turned best effort when the reference could be
turned: once the turned reference fails, the best effort (a local minimum of the same basin)
turned rarely succeeds. Measured on 1000 seeded far jumps from random configurations (the
robustness benchmark's far_warm): of the jumps the turned reference did not solve, the turned best
effort solved 1 of 15 (12 sections) and 0 of 69 (6 sections), the first random start most of the
rest; trying it first took the slowest 1.5 % of the 12-section jumps from 3 starts to 2 (about
2.1 ms to 1.5 ms). From the straight robot (on the axis, no azimuth) the turned best effort
stays first: there it solves most of what the first solve missed.

When no start meets the tolerance, the best effort is the candidate with the smallest pose error
``E = sqrt(|dp|^2 + (2 L sin(angle / 2))^2)`` (mm; L the robot's length), exactly the quantity the
restoration minimises: position and L times the rotation angle (the chord of the angle at radius
L: 2 L sin(angle / 2) = L angle to within 1 % below 0.5 rad).

A Search is anytime: ``run(max_starts)`` does a bounded share of the work, so the server can spread
a far jump over several ticks; ``finish()`` leaves the best answer in the solver.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterator, Sequence

import numpy as np

from pdqik.server.core.layout import OUTPUT_OFFSET
from pdqik.server.core.result import SolveStatus
from pdqik.server.core.robot import RobotModel
from pdqik.server.core.solver import IkSolver

_POS, _ORI = OUTPUT_OFFSET["position_error_mm"], OUTPUT_OFFSET["orientation_error_rad"]
_ITER, _EVALS, _STATUS = OUTPUT_OFFSET["iterations"], OUTPUT_OFFSET["evaluations"], OUTPUT_OFFSET["status"]
_TIP = OUTPUT_OFFSET["tip_position_mm"]
#: Below this distance from the base Z axis (relative to the robot's length) an azimuth is undefined.
_ON_AXIS = 1e-6


def pose_error_mm(position_error_mm: float, orientation_error_rad: float, length_mm: float) -> float:
    """The best effort's objective: sqrt(|dp|^2 + (2 L sin(angle / 2))^2), mm."""
    return math.hypot(position_error_mm, 2.0 * length_mm * math.sin(0.5 * orientation_error_rad))


def random_configuration(robot: RobotModel, rng: np.random.Generator, fraction: float = 1.0) -> np.ndarray:
    """A configuration uniform within ``fraction`` of the bending limits (theta) and uniform in
    [-pi, pi) (phi), rad: the search's random starts, and the seeded cases of its benchmarks and
    tests."""
    limits = fraction * np.array(robot.max_bending_rad())
    x = np.empty(2 * robot.n_sections)
    x[0::2] = rng.uniform(-limits, limits)
    x[1::2] = rng.uniform(-math.pi, math.pi, robot.n_sections)
    return x


def turned(config: Sequence[float] | np.ndarray, angle_rad: float) -> np.ndarray:
    """The configuration turned about the base Z axis: every phi plus ``angle_rad``."""
    x = np.array(config, dtype=float)
    x[1::2] = np.angle(np.exp(1j * (x[1::2] + angle_rad)))
    return x


class Search:
    """Further starts for the target of ``solver``'s last solve_raw.

    Args:
        solver: Its last solve_raw set the target and left the local best effort in its output.
        reference: The configuration the answers are kept near (the warm start of that solve).
        restarts: Random starts after the turned ones (default: the solver's options).
        seed: Seed of the random starts (default: the solver's options).
        budget_evaluations: Model evaluations of the whole search, the solve before it included
            (default: the options' max_evaluations; 0: none, each start bounded by that budget).
        collect: Starts tried after the first solution, to choose among several (0: stop at
            the first).
        distance: How far a candidate's output row is from where the robot is; of several
            solutions the nearest is kept (None: the first found).
        start_evaluations: Model evaluations one start may spend at most (0: what is left of
            the budget): bounds the work of one ``run(1)`` whatever the start.
    """

    def __init__(
        self,
        solver: IkSolver,
        reference: Sequence[float],
        *,
        restarts: int | None = None,
        seed: int | None = None,
        budget_evaluations: int | None = None,
        collect: int = 0,
        distance: Callable[[Sequence[float]], float] | None = None,
        start_evaluations: int = 0,
    ) -> None:
        self.solver = solver
        self.reference = np.array(reference, dtype=float)
        opts = solver.options
        self._length = solver.robot.total_length_mm
        self._best = tuple(solver.raw_output())
        self._iterations = int(self._best[solver.nx + _ITER])
        self._evaluations = int(self._best[solver.nx + _EVALS])
        self._starts = self._generate(
            opts.restarts if restarts is None else restarts, opts.search_seed if seed is None else seed
        )
        self._budget = opts.max_evaluations if budget_evaluations is None else budget_evaluations
        self.starts_tried = 0
        self._collect, self._distance = collect, distance
        self._start_cap = start_evaluations
        self._found_at = 0 if self.found else -1
        # a certificate says no configuration reaches it: nothing to search for
        self.exhausted = int(self._best[solver.nx + _STATUS]) == SolveStatus.UNREACHABLE

    @property
    def found(self) -> bool:
        """True once a candidate meets the tolerance."""
        return int(self._best[self.solver.nx + _STATUS]) == SolveStatus.OK

    @property
    def done(self) -> bool:
        """True when every start was tried, or a solution was found and ``collect`` more starts
        were tried since."""
        if self.exhausted:
            return True
        return self.found and self.starts_tried - self._found_at >= self._collect

    def run(self, max_starts: int | None = None, max_evaluations: int = 0) -> bool:
        """Tries up to ``max_starts`` more starts (all when None) within ``max_evaluations``
        model evaluations (0: no limit for this call); returns ``done``.

        The whole search's budget (budget_evaluations, when not 0) bounds everything it does,
        the solve it follows included: a spent budget ends it like its last start. A call's own
        limit only pauses it (the last start gets what is left of it).
        """
        tried, spent_before = 0, self._evaluations
        while not self.done and (max_starts is None or tried < max_starts):
            remaining = self._budget - self._evaluations if self._budget else 0
            if self._budget and remaining <= 0:
                self.exhausted = True
                break
            here = max_evaluations - (self._evaluations - spent_before) if max_evaluations else 0
            if max_evaluations and here <= 0:
                break
            start = next(self._starts, None)
            if start is None:
                self.exhausted = True
                break
            caps = [v for v in (remaining, here, self._start_cap) if v > 0]
            self._try(start, min(caps) if caps else 0)
            tried += 1
        return self.done

    def retarget(self) -> None:
        """Continues for the target of the solver's newest solve_raw: its result (from the best
        point so far) becomes the best, and the remaining starts go on from there."""
        self._best = tuple(self.solver.raw_output())
        if not self.found:
            self._found_at = -1
        elif self._found_at < 0:
            self._found_at = self.starts_tried

    def finish(self) -> int:
        """Leaves the best candidate in the solver (output buffer and warm start), with the
        iterations and evaluations of the whole search; returns its status code."""
        best = list(self._best)
        nx = self.solver.nx
        best[nx + _ITER], best[nx + _EVALS] = float(self._iterations), float(self._evaluations)
        self.solver.adopt(best)
        return int(best[nx + _STATUS])

    # -- internals ---------------------------------------------------------------------------
    def _try(self, start: np.ndarray, max_evaluations: int) -> None:
        solver, nx = self.solver, self.solver.nx
        code = solver.solve_from(start, self.reference, max_evaluations)
        self.starts_tried += 1
        out = tuple(solver.raw_output())
        self._iterations += int(out[nx + _ITER])
        self._evaluations += int(out[nx + _EVALS])
        if code >= SolveStatus.INVALID_NUMBER:
            return
        if code == SolveStatus.OK:
            if not self.found:
                self._best, self._found_at = out, self.starts_tried
            elif self._distance is not None and self._distance(out) < self._distance(self._best):
                self._best = out
        elif not self.found and self._error(out) < self._error(self._best):
            self._best = out

    def _error(self, out: Sequence[float]) -> float:
        nx = self.solver.nx
        return pose_error_mm(out[nx + _POS], out[nx + _ORI], self._length)

    def _generate(self, restarts: int, seed: int) -> Iterator[np.ndarray]:
        nx = self.solver.nx
        target = self.solver.last_target()
        randoms = self._random_starts(restarts, seed)
        reference_angle = self._azimuth_turn(self.reference, target)
        if reference_angle is not None:
            yield turned(self.reference, reference_angle)
            yield from itertools.islice(randoms, 1)  # before the turned best effort: see the docstring
        best = np.array(self._best[:nx])
        best_angle = self._azimuth_turn(best, target)
        if best_angle is not None:
            yield turned(best, best_angle)
        yield from randoms

    def _random_starts(self, restarts: int, seed: int) -> Iterator[np.ndarray]:
        rng = np.random.default_rng(seed)
        for _ in range(restarts):
            yield random_configuration(self.solver.robot, rng)

    def _azimuth_turn(self, config: np.ndarray, target: np.ndarray) -> float | None:
        tip = self.solver.tip_position_mm(config)
        floor = _ON_AXIS * self._length
        if math.hypot(tip[0], tip[1]) < floor or math.hypot(target[0], target[1]) < floor:
            return None
        return math.atan2(target[1], target[0]) - math.atan2(tip[1], tip[0])
