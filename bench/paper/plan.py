"""The paper's evaluation as a plan of runs, and its execution (Section III, Tables I-IV, Fig. 3-4).

For every robot of ``sections`` uniform 55 mm sections (100 deg limit, the paper's section):

* the four primitive paths with PDQ (``sqp-dq``, subtraction, Eq. 12), the paper's IJ
  (``pinv-jacobian``), Buss's damped least squares (``dls-jacobian``) and the SQP driver on the
  HTM pose error (``sqp-htm``): Tables I and II, Fig. 4 (``server/core/algorithms.py``);
* the circle and the square with PDQ and the division constraint (Eq. 16): Table IV;
* the complex path with PDQ and the paper's IJ: Table III. Its tip z axis points *away from the base origin*
  (reachable throughout); the paper's wording, pointing *at* (0, 0, L), is run as well, as
  ``complex_aim_at_L`` with PDQ, and reported with its errors (it leaves the workspace).

Repetitions are interleaved (repetition r of every variant before repetition r + 1), so that a
slow spell of the shared machine hits all variants of a path alike and their ratio stays fair.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pdqik.bench.paper import evaluation as ev
from pdqik.bench.paper.density import DensityMap, DensityOptions, feasible_solution_density, work_units
from pdqik.bench.paper.provenance import load_average, machine_info
from pdqik.bench.paper.rawdata import RunGroup, save_group
from pdqik.bench.paper.summary import Summary, fold_runs
from pdqik.common import target_paths as paths
from pdqik.common.progress import Progress
from pdqik.server.core import algorithms as alg
from pdqik.server.core.robot import RobotModel, uniform_robot
from pdqik.server.core.solver import IkSolver, SolverOptions

COMPLEX = "complex"
COMPLEX_AIM_AT_L = "complex_aim_at_L"
PLAN_PATHS = (*paths.PRIMITIVE_PATH_NAMES, COMPLEX, COMPLEX_AIM_AT_L)
DIVISION_PATHS = ("circle", "square")  # Table IV
#: The constraint label of the HTM algorithms' records: they iterate on the pose error.
POSE_ERROR = "pose_error"
# The variants (algorithm, constraint): PDQ in both constraint forms, the paper's IJ and the other
# two baselines on the HTM model.
PDQ, DIV = (alg.SQP_DQ, "subtraction"), (alg.SQP_DQ, "division")
IJ, DLS, SQP_HTM = (alg.PINV_JACOBIAN, POSE_ERROR), (alg.DLS_JACOBIAN, POSE_ERROR), (alg.SQP_HTM, POSE_ERROR)
BASELINES = (IJ, DLS, SQP_HTM)  # what PDQ is compared with, the paper's IJ first
VARIANTS = (PDQ, *BASELINES, DIV)  # the order of every table and plot
PLOT_POINTS = 1500  # path points kept per path for the plots


@dataclass(frozen=True)
class PaperConfig:
    """What `pdq-bench paper` runs.

    Attributes:
        sections: Robots to evaluate, by number of 55 mm sections.
        step_mm: Path point spacing, mm (the paper: 0.01).
        evaluation: Repetitions, time cap and feasibility tolerances.
        aim_at_repetitions: Repetitions of ``complex_aim_at_L`` (its errors repeat exactly).
        aim_at_sections: Robots on which ``complex_aim_at_L`` runs; None: every robot. Its
            infeasible steps are slow (the solver retries each through sub-targets).
        density: Settings of the Fig. 3 map; None skips it.
        density_sections: Robot of the Fig. 3 map (the paper: 3).
        label: "full" or "quick", for the report.
    """

    sections: tuple[int, ...] = tuple(range(3, 13))
    step_mm: float = 0.01
    evaluation: ev.EvaluationOptions = field(default_factory=ev.EvaluationOptions)
    aim_at_repetitions: int = 1
    aim_at_sections: tuple[int, ...] | None = None
    density: DensityOptions | None = field(default_factory=DensityOptions)
    density_sections: int = 3
    label: str = "full"


QUICK = PaperConfig(
    sections=(3, 4, 5, 6, 7),
    step_mm=0.5,
    evaluation=ev.EvaluationOptions(repetitions=2, time_cap_s=20.0, warmup_steps=50),
    aim_at_sections=(3,),
    density=DensityOptions(grid_points=17, starts=6, samples=100_000, directions=12),
    label="quick",
)


@dataclass(frozen=True)
class PaperResults:
    """Everything the report needs.

    Attributes:
        config: What was run.
        runs: One record per run (CSV rows).
        summaries: One per (algorithm, constraint, sections, path).
        backbones: (sections, path, algorithm, constraint) -> sampled configurations, rad.
        path_points: (sections, path) -> (<= PLOT_POINTS, 3) path positions, mm.
        density: The Fig. 3 map, or None.
        build_seconds: sections -> time to build or load the compiled solver, s.
        solver_keys: sections -> cache key of the compiled solver (identifies its source code).
        elapsed_s: Wall-clock time of the whole evaluation, s.
        machine: Where it ran (platform, CPU, git revision, load).
        groups: (sections, path, algorithm, constraint) -> the runs' per-step data, for the
            robot of ``plot_sections`` only (the plots use it; every robot's is in ``raw_files``).
        raw_files: The ``.npz`` files written, one per group (none without a raw folder).
        command: The command line that ran the evaluation, for the report.
    """

    config: PaperConfig
    runs: tuple[ev.RunRecord, ...]
    summaries: tuple[Summary, ...]
    backbones: dict
    path_points: dict
    density: DensityMap | None
    build_seconds: dict
    solver_keys: dict
    elapsed_s: float
    machine: dict
    groups: dict[tuple, RunGroup] = field(default_factory=dict)
    raw_files: tuple[Path, ...] = ()
    command: str = ""


def plot_sections(config: PaperConfig) -> int:
    """The robot whose runs are plotted step by step: the paper's 3 sections when run."""
    return 3 if 3 in config.sections else config.sections[0]


def variants_for(path_name: str) -> tuple[tuple[str, str], ...]:
    """(algorithm, constraint) pairs run on a path."""
    if path_name == COMPLEX_AIM_AT_L:
        return (PDQ,)
    if path_name == COMPLEX:
        return (PDQ, IJ)
    if path_name in DIVISION_PATHS:
        return (PDQ, *BASELINES, DIV)
    return (PDQ, *BASELINES)


def variant_options(variant: tuple[str, str]) -> SolverOptions:
    """The solver options of a variant: the paper's (``evaluation.paper_options``) for every
    algorithm, so that all are warm-started, capped and judged alike."""
    algorithm, constraint = variant
    if algorithm == alg.SQP_DQ:
        return ev.paper_options(constraint=constraint)
    return ev.paper_options(algorithm=algorithm)


def build_path(path_name: str, total_length_mm: float, step_mm: float) -> paths.TargetPath:
    """The target path of a plan entry (see the module docstring for the two complex paths)."""
    if path_name == COMPLEX:
        return paths.complex_path(
            total_length_mm, step_mm, aim_point_mm=(0.0, 0.0, 0.0), point_away_from_aim=True
        )
    if path_name == COMPLEX_AIM_AT_L:
        return paths.complex_path(total_length_mm, step_mm)  # aims at (0, 0, L)
    return paths.make_path(path_name, total_length_mm, step_mm)


def plan_paths(config: PaperConfig, sections: int) -> tuple[str, ...]:
    """The paths run on the robot of ``sections`` sections."""
    if config.aim_at_sections is None or sections in config.aim_at_sections:
        return PLAN_PATHS
    return tuple(p for p in PLAN_PATHS if p != COMPLEX_AIM_AT_L)


def _repetitions(config: PaperConfig, path_name: str) -> int:
    if path_name == COMPLEX_AIM_AT_L:
        return min(config.aim_at_repetitions, config.evaluation.repetitions)
    return config.evaluation.repetitions


def planned_steps(config: PaperConfig) -> int:
    """Solver calls the path runs will make (for the progress bar); builds the paths to count."""
    total = 0
    for n in config.sections:
        for name in plan_paths(config, n):
            steps = len(build_path(name, uniform_robot(n).total_length_mm, config.step_mm))
            total += steps * len(variants_for(name)) * _repetitions(config, name)
    return total


def _solvers(robot: RobotModel) -> tuple[dict, float]:
    begin = time.perf_counter()
    first = IkSolver(robot, variant_options(PDQ))
    solvers = {v: IkSolver(robot, variant_options(v), build=first.build_info) for v in VARIANTS if v != PDQ}
    return {PDQ: first, **solvers}, time.perf_counter() - begin


def _new_groups(config: PaperConfig, n: int, name: str, path: paths.TargetPath) -> dict[tuple, RunGroup]:
    reps, length = _repetitions(config, name), uniform_robot(n).total_length_mm
    return {
        v: RunGroup.create(ev.RunLabel(v[0], v[1], n, name, 0), reps, len(path), config.step_mm, length)
        for v in variants_for(name)
    }


def _run_path(
    solvers: dict,
    n: int,
    name: str,
    path: paths.TargetPath,
    *,
    config: PaperConfig,
    bar: Progress,
    store: dict,
) -> None:
    """All repetitions of every variant on one path, interleaved; appends to ``store``."""
    opts = config.evaluation
    groups = _new_groups(config, n, name, path)
    for variant in groups:
        ev.warm_up(solvers[variant], path, opts.warmup_steps)
    runs: dict[tuple, list] = {v: [] for v in groups}
    capped: set = set()
    reps = _repetitions(config, name)
    for rep in range(reps):
        for variant in groups:
            if variant in capped:
                continue  # a run that hit the time cap is not repeated: it is "did not converge"
            bar.note(f"{n} sections, {name}, {variant[0]}/{variant[1]}, repetition {rep + 1}/{reps}")
            trace = ev.track_path(solvers[variant], path, opts.time_cap_s)
            errors = ev.step_errors(trace, path)
            label = ev.RunLabel(variant[0], variant[1], n, name, rep)
            runs[variant].append(ev.summarise(trace, path, label, opts, errors))
            groups[variant].add(rep, trace, errors)
            if rep == 0:
                store["backbones"][(n, name, *variant)] = ev.backbone_sample(trace, opts.backbone_samples)
            if not trace.completed:
                capped.add(variant)
            bar.advance(len(path) * (reps - rep if not trace.completed else 1))
    for variant, group in groups.items():
        store["runs"].extend(runs[variant])
        store["summaries"].append(fold_runs(runs[variant], opts.time_cap_s))
        if store["raw_dir"] is not None:
            store["raw_files"].append(save_group(group, store["raw_dir"]))
        if n == plot_sections(config):
            store["groups"][(n, name, *variant)] = group


def run_plan(config: PaperConfig, bar: Progress | None = None, raw_dir: Path | None = None) -> PaperResults:
    """Runs the whole evaluation.

    Args:
        config: What to run.
        bar: Progress bar; a disabled one by default.
        raw_dir: Folder for the per-step data of every run (``rawdata.py``), written as each
            path finishes; None writes none.
    """
    begin, load_at_start = time.perf_counter(), load_average()
    density_units = work_units(config.density) if config.density else 0
    bar = bar or Progress(None, enabled=False)
    bar.total = planned_steps(config) + density_units
    store: dict = {"runs": [], "summaries": [], "backbones": {}, "path_points": {}, "groups": {}}
    store.update(raw_dir=raw_dir, raw_files=[])
    build_seconds, keys = {}, {}
    for n in config.sections:
        bar.note(f"{n} sections: building or loading the compiled solver")
        robot = uniform_robot(n)
        solvers, build_seconds[n] = _solvers(robot)
        keys[n] = solvers[PDQ].build_info.key
        for name in plan_paths(config, n):
            path = build_path(name, robot.total_length_mm, config.step_mm)
            keep = np.unique(np.linspace(0, len(path) - 1, PLOT_POINTS).round().astype(int))
            store["path_points"][(n, name)] = path.positions_mm[keep].copy()
            _run_path(solvers, n, name, path, config=config, bar=bar, store=store)
    density = None
    map_options = config.density
    if map_options is not None:
        bar.note(f"Fig. 3 maps: {map_options.grid_points}^2 points")
        density = feasible_solution_density(
            uniform_robot(config.density_sections),
            map_options,
            progress=lambda units: bar.advance(units, "Fig. 3 map"),
        )
    return PaperResults(
        config,
        tuple(store["runs"]),
        tuple(store["summaries"]),
        store["backbones"],
        store["path_points"],
        density,
        build_seconds,
        keys,
        time.perf_counter() - begin,
        machine_info(load_at_start),
        store["groups"],
        tuple(store["raw_files"]),
    )
