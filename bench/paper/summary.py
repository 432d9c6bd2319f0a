"""The repetitions of one (algorithm, constraint, robot, path) folded into one record (Tables I-IV).

Timing figures are medians over repetitions, so that one slow spell of the shared machine does not
move a table cell; accuracy figures are means and worst cases.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pdqik.bench.errors import EvaluationError
from pdqik.bench.paper.evaluation import RunRecord


@dataclass(frozen=True)
class Summary:
    """The repetitions of one (algorithm, constraint, sections, path) folded into one record.

    Timing: ``frequency_hz`` is the median over repetitions (``_min``/``_max`` the extremes);
    ``step_us_p50`` and ``step_us_p99`` are medians over repetitions of each run's percentile;
    ``step_us_max`` is the largest step seen. Accuracy: means of the runs' means, and the
    largest ``_max`` (runs start from the same first guess, so they repeat each other); the
    SBS forms are means of the runs' values, in the units of ``RunRecord``.
    """

    algorithm: str
    constraint: str
    sections: int
    path: str
    repetitions: int
    steps: int
    completed: bool
    converged: bool
    infeasible_steps: int
    first_infeasible_step: int
    outcome: str
    seconds_total: float
    frequency_hz: float
    frequency_hz_min: float
    frequency_hz_max: float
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


def _outcome(runs: list[RunRecord], time_cap_s: float) -> str:
    capped = [r for r in runs if not r.completed]
    if capped:
        r = capped[0]
        return (
            f"did not converge: time cap of {time_cap_s:g} s reached after {r.steps_solved} "
            f"of {r.steps} steps"
        )
    worst = max(runs, key=lambda r: r.infeasible_steps)
    if worst.infeasible_steps:
        return f"did not converge: {worst.infeasible_steps} of {worst.steps} steps infeasible"
    return "converged"


# Summary field, the RunRecord field it folds, and how the repetitions fold (finite values only).
_FOLDS = (
    ("seconds_total", "seconds", np.sum),
    ("frequency_hz", "frequency_hz", np.median),
    ("frequency_hz_min", "frequency_hz", np.min),
    ("frequency_hz_max", "frequency_hz", np.max),
    ("step_us_p50", "step_us_p50", np.median),
    ("step_us_p99", "step_us_p99", np.median),
    ("step_us_max", "step_us_max", np.max),
    ("tip_error_mm_mean", "tip_error_mm_mean", np.mean),
    ("tip_error_mm_max", "tip_error_mm_max", np.max),
    ("pitch_rad", "pitch_rad", np.mean),
    ("yaw_rad", "yaw_rad", np.mean),
    ("roll_rad", "roll_rad", np.mean),
    ("orientation_rad_max", "orientation_rad_max", np.max),
    ("sbs_eq14", "sbs_eq14", np.mean),
    ("sbs_squared", "sbs_squared", np.mean),
    ("sbs_squared_without_first_step", "sbs_squared_without_first_step", np.mean),
    ("iterations_mean", "iterations_mean", np.mean),
    ("iterations_max", "iterations_max", np.max),
    ("evaluations_mean", "evaluations_mean", np.mean),
)


def _fold(runs: list[RunRecord], field: str, fn) -> float:
    values = np.array([getattr(r, field) for r in runs], dtype=float)
    values = values[np.isfinite(values)]
    return float(fn(values)) if values.size else math.nan


def fold_runs(runs: list[RunRecord], time_cap_s: float) -> Summary:
    """Folds the repetitions of one (algorithm, constraint, sections, path) into a Summary.

    Raises:
        EvaluationError: ``runs`` is empty or mixes different algorithms, robots or paths.
    """
    if not runs:
        raise EvaluationError("fold_runs needs at least one run; got none.")
    keys = {(r.algorithm, r.constraint, r.sections, r.path) for r in runs}
    if len(keys) != 1:
        raise EvaluationError(f"fold_runs got runs of {sorted(keys)}; pass one group at a time.")
    first = runs[0]
    return Summary(
        algorithm=first.algorithm,
        constraint=first.constraint,
        sections=first.sections,
        path=first.path,
        repetitions=len(runs),
        steps=first.steps,
        completed=all(r.completed for r in runs),
        converged=all(r.converged for r in runs),
        infeasible_steps=max(r.infeasible_steps for r in runs),
        first_infeasible_step=min(
            (r.first_infeasible_step for r in runs if r.first_infeasible_step >= 0), default=-1
        ),
        outcome=_outcome(runs, time_cap_s),
        **{name: _fold(runs, field, fn) for name, field, fn in _FOLDS},
    )
