"""The raw per-step data of every run: one compressed ``.npz`` per (robot, path, algorithm, constraint).

Every repetition of a variant is in its file, so that any metric of the report can be recomputed
from it (the test suite does so for the quick run). Runs start from the same first guess and the
compiled solver is deterministic, so the repetitions' configurations repeat each other: the file
holds the per-step outputs of repetition 0 once, each repetition's solve times and statuses, and
``same_as_first`` says, per repetition, whether its outputs equal repetition 0's bit for bit. A
repetition that does not (none has so far) gets its own per-step arrays, suffixed ``_rep<r>``.
The desired path is not stored: ``pdqik.bench.paper.plan.build_path(path, total_length_mm,
step_mm)`` rebuilds it exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pdqik.bench.paper.evaluation import OUT_EVALS, OUT_ITER, OUT_Q, OUT_TIP, PathTrace, RunLabel, StepErrors

RAW_DIR_NAME = "raw"
NOT_RUN = -1  # status and step_ns past the end of a run (a capped run, a repetition not run)

# Key, and what it holds, in the order of the report's description of the files.
PER_STEP_KEYS = {
    "configuration_rad": "(K, 2n) theta_1, phi_1, ..., theta_n, phi_n after each step, rad",
    "tip_position_mm": "(K, 3) achieved tip position (forward kinematics), mm",
    "tip_orientation_wxyz": "(K, 4) achieved tip quaternion, w first",
    "tip_error_mm": "(K,) distance from the path point, mm (NaN: output not finite)",
    "orientation_error_rad": "(K, 3) |pitch|, |yaw|, |roll| from desired to achieved, rad",
    "iterations": "(K,) iterations of each step (SQP or inverse-Jacobian steps)",
    "evaluations": "(K,) model evaluations of each step (the line searches' included)",
}
PER_RUN_KEYS = {
    "status": "(R, K) solver status per step (0 ok, 1 at bound, 2 unreachable, 3 not converged, "
    "4 invalid; -1 not run)",
    "step_ns": "(R, K) wall-clock time of each solve call, ns (-1 not run)",
    "wall_s": "(R,) time of the whole timed loop, s (Eq. 13: frequency = steps_solved / wall_s)",
    "steps_solved": "(R,) steps solved (less than K when the time cap stopped the run)",
    "completed": "(R,) the run reached the end of the path",
    "same_as_first": "(R,) the run's per-step outputs equal repetition 0's bit for bit",
}
META_KEYS = {
    "sections": "number of 55 mm sections",
    "path": "path name",
    "algorithm": "sqp-dq, pinv-jacobian, dls-jacobian or sqp-htm (server/core/algorithms.py)",
    "constraint": "subtraction or division (sqp-dq); pose_error (the HTM algorithms)",
    "step_mm": "path point spacing asked for, mm",
    "total_length_mm": "robot length L, mm",
}


def per_step_arrays(trace: PathTrace, errors: StepErrors) -> dict[str, np.ndarray]:
    """The ``PER_STEP_KEYS`` arrays of one run."""
    out, nx = trace.outputs, trace.angles
    return {
        "configuration_rad": out[:, :nx].copy(),
        "tip_position_mm": out[:, nx + OUT_TIP : nx + OUT_TIP + 3].copy(),
        "tip_orientation_wxyz": out[:, nx + OUT_Q : nx + OUT_Q + 4].copy(),
        "tip_error_mm": errors.tip_mm,
        "orientation_error_rad": errors.orientation_rad,
        "iterations": out[:, nx + OUT_ITER].astype(np.int32),
        "evaluations": out[:, nx + OUT_EVALS].astype(np.int32),
    }


@dataclass
class RunGroup:
    """Every repetition of one (robot, path, algorithm, constraint), collected as they run.

    Attributes:
        label: The variant (``repetition`` is 0).
        step_mm: Path point spacing asked for, mm.
        total_length_mm: Robot length L, mm.
        first: Per-step arrays of repetition 0 (``PER_STEP_KEYS``), empty until it ran.
        runs: Per-run arrays (``PER_RUN_KEYS``), R rows, K = path points columns.
        others: Per-step arrays of repetitions whose outputs differ from repetition 0's.
    """

    label: RunLabel
    step_mm: float
    total_length_mm: float
    first: dict[str, np.ndarray] = field(default_factory=dict)
    runs: dict[str, np.ndarray] = field(default_factory=dict)
    others: dict[int, dict[str, np.ndarray]] = field(default_factory=dict)

    @classmethod
    def create(cls, label: RunLabel, repetitions: int, points: int, step_mm: float, length_mm: float):
        """An empty group for ``repetitions`` runs along a path of ``points`` points."""
        runs: dict[str, np.ndarray] = {
            "status": np.full((repetitions, points), NOT_RUN, dtype=np.int8),
            "step_ns": np.full((repetitions, points), NOT_RUN, dtype=np.int64),
            "wall_s": np.full(repetitions, math.nan),
            "steps_solved": np.zeros(repetitions, dtype=np.int64),
            "completed": np.zeros(repetitions, dtype=bool),
            "same_as_first": np.zeros(repetitions, dtype=bool),
        }
        return cls(label, step_mm, length_mm, runs=runs)

    @property
    def name(self) -> str:
        """File stem: ``<sections>s_<path>_<algorithm>_<constraint>``."""
        lab = self.label
        return f"{lab.sections}s_{lab.path}_{lab.algorithm}_{lab.constraint}"

    def add(self, repetition: int, trace: PathTrace, errors: StepErrors) -> None:
        """Records run ``repetition`` (its errors from ``evaluation.step_errors``)."""
        k, runs = trace.outputs.shape[0], self.runs
        runs["status"][repetition, :k] = trace.status
        runs["step_ns"][repetition, :k] = trace.step_ns
        runs["wall_s"][repetition] = trace.wall_s
        runs["steps_solved"][repetition] = k
        runs["completed"][repetition] = trace.completed
        arrays = per_step_arrays(trace, errors)
        if not self.first:
            self.first = arrays
        same = all(np.array_equal(arrays[key], self.first[key], equal_nan=True) for key in arrays)
        runs["same_as_first"][repetition] = same
        if not same:
            self.others[repetition] = arrays

    def timed_runs(self) -> list[tuple[np.ndarray, float]]:
        """Each run's solve times, us, and loop time, s (the repetitions that ran, in order)."""
        runs = self.runs
        return [
            (runs["step_ns"][r, :k] * 1e-3, float(runs["wall_s"][r]))
            for r, k in enumerate(runs["steps_solved"])
            if k
        ]

    def arrays(self) -> dict[str, np.ndarray]:
        """Everything the file holds, by key."""
        lab = self.label
        meta = dict(
            sections=lab.sections,
            path=lab.path,
            algorithm=lab.algorithm,
            constraint=lab.constraint,
            step_mm=self.step_mm,
            total_length_mm=self.total_length_mm,
        )
        out = {key: np.asarray(value) for key, value in meta.items()}
        out.update(self.first)
        out.update(self.runs)
        for rep, arrays in self.others.items():
            out.update({f"{key}_rep{rep}": value for key, value in arrays.items()})
        return out


def save_group(group: RunGroup, folder: Path) -> Path:
    """Writes ``<folder>/<group.name>.npz`` (compressed); returns the file."""
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / f"{group.name}.npz"
    np.savez_compressed(target, allow_pickle=False, **group.arrays())
    return target


def load_group(file: Path) -> dict[str, np.ndarray]:
    """The arrays of a file written by ``save_group``, by key (0-d arrays for the metadata)."""
    with np.load(file, allow_pickle=False) as data:
        return {key: data[key] for key in data.files}


def describe(files: tuple[Path, ...], folder_name: str = RAW_DIR_NAME) -> list[str]:
    """Markdown: where the raw files are, how big, and what every key holds."""
    size_mb = sum(f.stat().st_size for f in files if f.exists()) / 1e6
    lines = [
        "## Raw data",
        "",
        f"Every run's per-step data: `{folder_name}/<sections>s_<path>_<algorithm>_<constraint>.npz` "
        f"next to this report in the run's output folder ({len(files)} files, {size_mb:.1f} MB; "
        "a copy of the report published in the repository leaves them out for their size, and "
        "the command above writes them again). Load one with `numpy.load`; K is the number of "
        "path points, R of repetitions, n of sections. The repetitions start from the same first "
        "guess and repeat each other: the per-step outputs are stored once (repetition 0), "
        "`same_as_first` confirms it per repetition, and a repetition that differed would have "
        "its own arrays, suffixed `_rep<r>`. The desired path is rebuilt exactly by "
        "`pdqik.bench.paper.plan.build_path(path, total_length_mm, step_mm)`.",
        "",
        "| Key | Holds |",
        "|---|---|",
    ]
    for keys in (PER_STEP_KEYS, PER_RUN_KEYS, META_KEYS):
        lines += [f"| `{key}` | {text} |" for key, text in keys.items()]
    return [*lines, ""]
