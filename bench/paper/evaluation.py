"""Running one IK algorithm along one target path and measuring it as the paper does (Section III).

One *run* solves every pose of a path in order, warm-started from the previous solution and
starting from the paper's first guess (0.01 rad for every angle). It is timed as Eq. 13 asks:
frequency = path steps / wall-clock time of the whole loop. The loop also keeps every step's own
solve time (for p50/p99/max) and the solver's outputs, from which the errors and the sequential
backbone smoothness (Eq. 14 and its squared form, ``sbs.py``) are computed afterwards, outside
the timed loop.

A run that passes its time cap stops there and is recorded as not completed; a run is *converged*
only when it completed and every step is feasible (tip error and orientation error within the
tolerances of ``EvaluationOptions``). Neither kind is dropped: both are records like any other.
"""

from __future__ import annotations

import gc
import math
import time
from dataclasses import dataclass, fields

import numpy as np

from pdqik.bench.errors import EvaluationError
from pdqik.bench.paper import metrics, sbs
from pdqik.common.target_paths import TargetPath
from pdqik.server.core.layout import OUTPUT_OFFSET
from pdqik.server.core.solver import IkSolver, SolverOptions

# offsets after the nx angles in the solver's output buffer
OUT_Q, OUT_TIP, OUT_ITER, OUT_EVALS = (
    OUTPUT_OFFSET[k] for k in ("tip_dq", "tip_position_mm", "iterations", "evaluations")
)
STATUS_NAMES = ("ok", "at_bound", "unreachable", "not_converged", "invalid")


def paper_options(**changes: object) -> SolverOptions:
    """The options of the paper's evaluation, for every algorithm alike (``changes`` picks it):
    each iteration from the previous solution (0.01 rad first), with the continuation fallback of
    this project's earlier reports for a first step the iteration misses, and without the
    product's restoration and restarts (they would change which solution a path starts on, and
    the figures would no longer be the paper's methods)."""
    return SolverOptions(**{"restore": False, "restarts": 0, "continuation_steps": 16, **changes})  # type: ignore[arg-type]


def _check_positive(name: str, value: object, hint: str) -> None:
    number = float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else math.nan
    if not (0.0 < number < math.inf):
        raise EvaluationError(f"{name} = {value!r}, allowed a finite number > 0. {hint}")


@dataclass(frozen=True)
class EvaluationOptions:
    """How runs are repeated, capped and judged.

    Attributes:
        repetitions: Runs per (algorithm, path), integer >= 1 (the paper: 20).
        time_cap_s: Wall-clock limit of one run, s; a run that passes it is "did not converge".
        feasible_tip_mm: Largest tip error of a feasible step, mm.
        feasible_orientation_rad: Largest pitch, yaw or roll error of a feasible step, rad (the
            paper's "practical threshold" is 1e-5 rad).
        warmup_steps: Untimed steps solved before the first repetition, so that one-time costs
            (page faults, lazy symbol binding) are not charged to it.
        backbone_samples: Configurations kept from the first repetition for the backbone plots.
    """

    repetitions: int = 20
    time_cap_s: float = 600.0
    feasible_tip_mm: float = 1e-3
    feasible_orientation_rad: float = 1e-5
    warmup_steps: int = 200
    backbone_samples: int = 8

    def __post_init__(self) -> None:
        for name, low, high in (
            ("repetitions", 1, 10_000),
            ("warmup_steps", 0, 1_000_000),
            ("backbone_samples", 0, 1_000),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
                raise EvaluationError(
                    f"{name} = {value!r}, allowed an integer in [{low}, {high}]. "
                    "The paper repeats every path 20 times."
                )
        _check_positive("time_cap_s", self.time_cap_s, "Pass the per-run limit in s, e.g. 600.")
        _check_positive("feasible_tip_mm", self.feasible_tip_mm, "Pass a tolerance in mm, e.g. 1e-3.")
        _check_positive(
            "feasible_orientation_rad", self.feasible_orientation_rad, "Pass a tolerance in rad, e.g. 1e-5."
        )


@dataclass(frozen=True)
class PathTrace:
    """The raw outcome of one run.

    Attributes:
        outputs: (K, nx + OUTPUT_EXTRA) solver output buffer after each solved step (K <= path length).
        status: (K,) solver status codes.
        step_ns: (K,) wall-clock time of each solve call, ns.
        wall_s: Wall-clock time of the whole timed loop, s (Eq. 13's computation time).
        completed: False when the time cap stopped the run before the end of the path.
        angles: nx = 2 n, the number of configuration values at the start of each output row.
    """

    outputs: np.ndarray
    status: np.ndarray
    step_ns: np.ndarray
    wall_s: float
    completed: bool
    angles: int


def track_path(solver: IkSolver, path: TargetPath, time_cap_s: float) -> PathTrace:
    """Solves every pose of ``path`` in order from the paper's first guess, timing the loop.

    The garbage collector is paused during the loop so that a collection of unrelated objects
    is not charged to one step; the loop itself allocates no containers.

    Args:
        solver: The solver to run (it is reset to 0.01 rad for every angle first).
        path: The target path.
        time_cap_s: The run stops after the first step that ends past this many seconds.
    """
    poses = path.poses()
    count = poses.shape[0]
    view = np.frombuffer(memoryview(solver.raw_output()), dtype=np.float64)  # live view of the C buffer
    outputs = np.empty((count, view.shape[0]))
    status = np.empty(count, dtype=np.int64)
    step_ns = np.empty(count, dtype=np.int64)
    solve, clock, done = solver.solve_raw, time.perf_counter_ns, count
    solver.reset()
    paused = gc.isenabled()
    gc.disable()
    try:
        start = clock()
        deadline = start + int(time_cap_s * 1e9)
        for k in range(count):
            t0 = clock()
            status[k] = solve(poses[k])
            t1 = clock()
            step_ns[k] = t1 - t0
            outputs[k] = view
            if t1 > deadline:
                done = k + 1
                break
        wall_s = (clock() - start) * 1e-9
    finally:
        if paused:
            gc.enable()
    return PathTrace(
        outputs[:done], status[:done], step_ns[:done], wall_s, done == count, 2 * solver.robot.n_sections
    )


@dataclass(frozen=True)
class RunRecord:
    """The measured figures of one run (one CSV row).

    Errors are means over the solved steps unless named ``_max``. Units: mm, rad, Hz, us; the
    SBS forms (``sbs.py``): ``sbs_eq14`` rad per section per step, ``sbs_squared`` and
    ``sbs_squared_without_first_step`` rad^2 per step.
    """

    algorithm: str
    constraint: str
    sections: int
    path: str
    repetition: int
    steps: int
    steps_solved: int
    completed: bool
    converged: bool
    infeasible_steps: int
    first_infeasible_step: int
    status_ok: int
    status_at_bound: int
    status_unreachable: int
    status_not_converged: int
    status_invalid: int
    seconds: float
    frequency_hz: float
    step_us_p50: float
    step_us_p99: float
    step_us_max: float
    tip_error_mm_mean: float
    tip_error_mm_max: float
    pitch_rad: float
    yaw_rad: float
    roll_rad: float
    orientation_rad_max: float
    sbs_eq14: float
    sbs_squared: float
    sbs_squared_without_first_step: float
    iterations_mean: float
    iterations_max: float
    evaluations_mean: float

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Column order of the CSV."""
        return tuple(f.name for f in fields(cls))


@dataclass(frozen=True)
class RunLabel:
    """What a run was: algorithm, constraint, robot and path, and which repetition."""

    algorithm: str
    constraint: str
    sections: int
    path: str
    repetition: int


_STATUS_FIELDS = (
    "status_ok",
    "status_at_bound",
    "status_unreachable",
    "status_not_converged",
    "status_invalid",
)


def _status_counts(status: np.ndarray) -> list[int]:
    counts = np.bincount(np.clip(status, 0, 4), minlength=5)
    return [int(counts[0]), int(counts[1]), int(counts[2]), int(counts[3]), int(counts[4:].sum())]


@dataclass(frozen=True)
class StepErrors:
    """Per-step errors of a run against the desired path (not the solver's own error fields).

    Attributes:
        tip_mm: (K,) distance of the achieved tip from the path point, mm; NaN where the
            solver's output is not finite.
        orientation_rad: (K, 3) |pitch|, |yaw|, |roll| of the rotation from desired to
            achieved, rad (``metrics.orientation_error_rad``); NaN likewise.
    """

    tip_mm: np.ndarray
    orientation_rad: np.ndarray

    @property
    def finite(self) -> np.ndarray:
        """(K,) True where the step's output was finite."""
        return np.isfinite(self.tip_mm)


def step_errors(trace: PathTrace, path: TargetPath) -> StepErrors:
    """Tip and orientation error of every solved step of ``trace`` against ``path``."""
    out, k, nx = trace.outputs, trace.outputs.shape[0], trace.angles
    finite = np.all(np.isfinite(out[:, : nx + OUT_TIP + 3]), axis=1)
    tip, ori = np.full(k, math.nan), np.full((k, 3), math.nan)
    if finite.any():
        good = out[finite]
        tip[finite] = metrics.tip_error_mm(
            good[:, nx + OUT_TIP : nx + OUT_TIP + 3], path.positions_mm[:k][finite]
        )
        ori[finite] = metrics.orientation_error_rad(
            good[:, nx + OUT_Q : nx + OUT_Q + 4], path.orientations_wxyz[:k][finite]
        )
    return StepErrors(tip, ori)


def _mean(values: np.ndarray) -> float:
    return float(np.mean(values)) if values.size else math.nan


def _max(values: np.ndarray) -> float:
    return float(np.max(values)) if values.size else math.nan


def _timing(trace: PathTrace) -> dict[str, float]:
    if not trace.step_ns.size:
        return {"p50": math.nan, "p99": math.nan, "max": math.nan}
    return metrics.percentiles_us(trace.step_ns * 1e-3)


def summarise(
    trace: PathTrace,
    path: TargetPath,
    label: RunLabel,
    options: EvaluationOptions,
    errors: StepErrors | None = None,
) -> RunRecord:
    """Computes the paper's metrics of one run against the desired path.

    A step whose output is not finite counts as infeasible and is left out of the means and
    of the SBS (whose differences then bridge it). ``errors`` are ``step_errors(trace, path)``,
    computed here when not given.
    """
    out, k, nx = trace.outputs, trace.outputs.shape[0], trace.angles
    errors = step_errors(trace, path) if errors is None else errors
    finite = errors.finite
    tip, ori = errors.tip_mm[finite], errors.orientation_rad[finite]
    feasible = np.zeros(k, dtype=bool)
    feasible[finite] = (tip <= options.feasible_tip_mm) & (
        ori.max(axis=1) <= options.feasible_orientation_rad
    )
    bad = np.flatnonzero(~feasible)
    smooth = sbs.smoothness(out[finite, 0:nx:2], out[finite, 1:nx:2])
    times = _timing(trace)
    counts = dict(zip(_STATUS_FIELDS, _status_counts(trace.status), strict=True))
    return RunRecord(
        algorithm=label.algorithm,
        constraint=label.constraint,
        sections=label.sections,
        path=label.path,
        repetition=label.repetition,
        steps=len(path),
        steps_solved=k,
        completed=trace.completed,
        converged=bool(trace.completed and bad.size == 0),
        infeasible_steps=int(bad.size),
        first_infeasible_step=int(bad[0]) if bad.size else -1,
        **counts,
        seconds=trace.wall_s,
        frequency_hz=metrics.frequency_hz(k, trace.wall_s) if k and trace.wall_s > 0 else math.nan,
        step_us_p50=times["p50"],
        step_us_p99=times["p99"],
        step_us_max=times["max"],
        tip_error_mm_mean=_mean(tip),
        tip_error_mm_max=_max(tip),
        pitch_rad=_mean(ori[:, 0]),
        yaw_rad=_mean(ori[:, 1]),
        roll_rad=_mean(ori[:, 2]),
        orientation_rad_max=_max(ori),
        sbs_eq14=smooth.eq14,
        sbs_squared=smooth.squared,
        sbs_squared_without_first_step=smooth.squared_without_first_step,
        iterations_mean=_mean(out[:, nx + OUT_ITER]),
        iterations_max=_max(out[:, nx + OUT_ITER]),
        evaluations_mean=_mean(out[:, nx + OUT_EVALS]),
    )


def backbone_sample(trace: PathTrace, count: int) -> np.ndarray:
    """``count`` configurations (rows of theta_1, phi_1, ...) evenly spaced along a run, rad."""
    out, nx = trace.outputs, trace.angles
    if not out.shape[0] or count < 1:
        return np.empty((0, nx))
    index = np.unique(np.linspace(0, out.shape[0] - 1, count).round().astype(int))
    return np.ascontiguousarray(out[index, :nx])


def warm_up(solver: IkSolver, path: TargetPath, steps: int) -> None:
    """Solves the first ``steps`` poses untimed, then resets the solver to the first guess."""
    poses = path.poses()
    solver.reset()
    for k in range(min(steps, poses.shape[0])):
        solver.solve_raw(poses[k])
    solver.reset()
