"""`pdq-bench solver`: per-solve timing along the paper's circle, PDQ and its baselines side by side.

Each pass resets the solver to the paper's first guess (0.01 rad) and tracks the whole circle
(radius 12% of L at 90% height, tip along Z0) through the public Python API, timing every call.
The algorithms (``server/core/algorithms.py``: PDQ ``sqp-dq``, the paper's IJ ``pinv-jacobian``,
``dls-jacobian``, ``sqp-htm``) share one compiled library per robot and their passes alternate,
so all see the same machine state. Each record carries the iterations and model evaluations per
step, and the time per iteration (the call's own cost spread over its iterations).
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from pdqik.bench.errors import BenchOptionsError
from pdqik.bench.paper.metrics import percentiles_us
from pdqik.common.progress import Progress
from pdqik.common.target_paths import circle
from pdqik.server.core.algorithms import ALGORITHMS, SQP_DQ
from pdqik.server.core.robot import uniform_robot
from pdqik.server.core.solver import IkSolver, SolverOptions, SolveStatus

_log = logging.getLogger("pdqik.bench")

DEFAULT_SECTIONS = tuple(range(3, 13))


@dataclass(frozen=True)
class SolverBenchRecord:
    """One algorithm on one robot, pooled over all passes (times in us, errors in mm / rad).

    ``hz`` is steps over the median pass time; ``us_per_iteration`` is that pass time per step over
    the mean iterations per step (1 / (hz x iterations), the call's own cost included), as the
    paper report's PDQ/IJ paragraph counts it.
    """

    algorithm: str
    sections: int
    steps: int
    passes: int
    tol_constraint: float
    p50_us: float
    p99_us: float
    max_us: float
    hz: float
    iterations_mean: float
    evaluations_mean: float
    us_per_iteration: float
    converged_fraction: float
    tip_error_mm_max: float
    tip_error_mm_mean: float
    orientation_error_rad_max: float


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Flags of `pdq-bench solver`."""
    p.add_argument(
        "--sections",
        type=int,
        nargs="+",
        default=list(DEFAULT_SECTIONS),
        metavar="N",
        help="robots to time: N sections of 55 mm, 100 deg (default: 3 to 12)",
    )
    p.add_argument(
        "--algorithms",
        nargs="+",
        default=list(ALGORITHMS),
        choices=list(ALGORITHMS),
        help=f"algorithms to time in the same run (default: all, {', '.join(ALGORITHMS)})",
    )
    p.add_argument("--step-mm", type=float, default=0.01, help="path step, mm (default: the paper's 0.01)")
    p.add_argument("--passes", type=int, default=5, help="passes over the circle per algorithm (default: 5)")
    p.add_argument(
        "--tolerance-sweep",
        action="store_true",
        help="also time PDQ on the first robot with constraint tolerances 1e-8 and 1e-10 mm "
        "(what a tighter tolerance costs)",
    )
    p.add_argument("--json", type=Path, metavar="PATH", help="also write the records as a JSON list to PATH")


def _one_pass(solver: IkSolver, poses: np.ndarray, times_ns: np.ndarray, out: np.ndarray) -> float:
    """Tracks the path once from the first guess; returns the wall time of the pass, s."""
    solve, clock = solver.solve, time.perf_counter_ns
    solver.reset()
    start = time.perf_counter()
    for k in range(len(poses)):
        t0 = clock()
        r = solve(poses[k])
        times_ns[k] = clock() - t0
        out[k] = (r.status, r.position_error_mm, r.orientation_error_rad, r.iterations, r.evaluations)
    return time.perf_counter() - start


def _bench(
    configs: list[tuple[str, int, SolverOptions]], step_mm: float, passes: int
) -> list[SolverBenchRecord]:
    """Times every (label, sections, options), alternating their passes."""
    solvers: list[IkSolver] = []
    paths: list[np.ndarray] = []
    data: list[tuple[list[np.ndarray], list[np.ndarray], list[float]]] = []  # times, outputs, walls
    builds: dict = {}  # one compiled library per robot, shared by its algorithms
    for _, n, opts in configs:
        robot = uniform_robot(n)
        solvers.append(IkSolver(robot, opts, build=builds.get(n)))
        builds[n] = solvers[-1].build_info
        paths.append(np.ascontiguousarray(circle(robot.total_length_mm, step_mm).poses()))
        data.append(([], [], []))
    with Progress(passes * len(configs), "pdq-bench solver", unit="pass") as bar:
        for _ in range(passes):
            for i, solver in enumerate(solvers):
                times = np.empty(len(paths[i]), dtype=np.int64)
                out = np.empty((len(paths[i]), 5))
                wall = _one_pass(solver, paths[i], times, out)
                data[i][0].append(times)
                data[i][1].append(out)
                data[i][2].append(wall)
                bar.advance(1, f"{configs[i][0]}, {configs[i][1]} sections")
    return [_record(cfg, paths[i], *data[i], passes) for i, cfg in enumerate(configs)]


def _record(cfg, path, times, outs, walls, passes) -> SolverBenchRecord:
    label, n, opts = cfg
    t_us = np.concatenate(times) / 1e3
    o = np.concatenate(outs)
    pc = percentiles_us(t_us)
    return SolverBenchRecord(
        algorithm=label,
        sections=n,
        steps=len(path),
        passes=passes,
        tol_constraint=opts.tol_constraint,
        p50_us=pc["p50"],
        p99_us=pc["p99"],
        max_us=pc["max"],
        hz=float(len(path) / np.median(walls)),
        iterations_mean=float(o[:, 3].mean()),
        evaluations_mean=float(o[:, 4].mean()),
        us_per_iteration=float(1e6 * np.median(walls) / len(path) / max(o[:, 3].mean(), 1e-12)),
        converged_fraction=float(np.mean(o[:, 0] == SolveStatus.OK)),
        tip_error_mm_max=float(o[:, 1].max()),
        tip_error_mm_mean=float(o[:, 1].mean()),
        orientation_error_rad_max=float(o[:, 2].max()),
    )


def _print_table(records: list[SolverBenchRecord]) -> None:
    head = (
        f"{'algorithm':<14}{'n':>3}{'tol':>7}{'steps':>8}{'p50 us':>9}{'p99 us':>9}{'max us':>10}{'kHz':>8}"
        f"{'iter':>6}{'evals':>6}{'us/it':>7}{'conv':>7}{'tip max mm':>12}{'tip mean mm':>12}"
        f"{'ori max rad':>12}"
    )
    print(head)
    for r in records:
        print(
            f"{r.algorithm:<14}{r.sections:>3}{r.tol_constraint:>7.0e}{r.steps:>8}{r.p50_us:>9.2f}{r.p99_us:>9.2f}"
            f" {r.max_us:>9.0f}{r.hz / 1e3:>8.1f}{r.iterations_mean:>6.2f}{r.evaluations_mean:>6.2f}"
            f"{r.us_per_iteration:>7.2f}{r.converged_fraction:>7.3f}"
            f"{r.tip_error_mm_max:>12.2e}{r.tip_error_mm_mean:>12.2e}{r.orientation_error_rad_max:>12.2e}"
        )


def run(args: argparse.Namespace) -> int:
    """Runs the benchmark; prints the table and writes --json."""
    if args.step_mm <= 0 or args.passes < 1 or any(n < 1 for n in args.sections):
        raise BenchOptionsError(
            f"--step-mm {args.step_mm}, --passes {args.passes}, --sections {args.sections}: allowed "
            f"--step-mm > 0, --passes >= 1, --sections >= 1"
        )
    records: list[SolverBenchRecord] = []
    for n in args.sections:
        configs = [(a, n, SolverOptions(algorithm=a)) for a in args.algorithms]
        _log.info("%d sections: building/loading solvers, then %d passes each", n, args.passes)
        records += _bench(configs, args.step_mm, args.passes)
    if args.tolerance_sweep:
        n = args.sections[0]
        # the algorithm stays sqp-dq: the records tell the tolerances apart by tol_constraint
        configs = [(SQP_DQ, n, SolverOptions(tol_constraint=t)) for t in (1e-6, 1e-8, 1e-10)]
        records += _bench(configs, args.step_mm, args.passes)
    _print_table(records)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps([asdict(r) for r in records], indent=2))
        _log.info("wrote %s", args.json)
    return 0
