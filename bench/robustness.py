"""`pdq-bench robustness`: does the robot get where it is sent, safely, whatever it is sent?

For each robot and case family (bench/robust_cases.py) it prints and writes (--json PATH):
cases, success rate, status truthfulness (OK said of a configuration that misses the tolerance,
or not said of one that meets it, judged by bench/robust_judge.py with the Eq. 1-3 kinematics),
solve or answer time p50 / p99 / max, the largest per-tick backbone-point, cable and bending
displacement against the robot's motion limits, and ticks spent non-OK on reachable targets.

Far jumps and nearby starts are single exact solves (IkSolver.solve: no motion limits). The tick
families run what the server sends: the core Tracker (solve, search, nearest branch, motion
limits) at 1 kHz of simulated time, with the solve and search budgets a server fits to its
default 1 ms deadline (core/tracker.py streaming_tracker).
"""

from __future__ import annotations

import argparse
import gc
import json
import logging
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from pdqik.bench import robust_cases as cases
from pdqik.bench.errors import BenchOptionsError
from pdqik.bench.robust_judge import Mover, backbone_bound_mm, status_is_true
from pdqik.common.statistics import percentiles
from pdqik.server.core.robot import RobotModel, load_robot
from pdqik.server.core.search import random_configuration
from pdqik.server.core.solver import IkSolver, SolveStatus
from pdqik.server.core.tracker import Motion, Tracker, TrackerOptions, streaming_tracker

_log = logging.getLogger("pdqik.bench")

REPO_ROBOTS = Path(__file__).resolve().parents[1] / "robots"
DEFAULT_ROBOTS = ("paper3", "uniform4", "uniform6", "uniform12", "unequal4")
FAMILIES = ("far_straight", "far_warm", "nearby", "departures", "figure_eight", "unreachable")
TICK_S = 0.001
#: The server's default deadline (one 1 kHz period): the tracker's budgets are fitted to it.
DEADLINE_NS = 1_000_000
SETTLE_TICKS = 5000
#: A return to the path farther than this (largest cable travel from before the episode) is a
#: branch flip, mm.
FLIP_CABLE_MM = 1.0


@dataclass
class FamilyRecord:
    """The figures of one family on one robot (times us, displacements mm / rad)."""

    family: str
    robot: str
    cases: int = 0
    succeeded: int = 0
    wrong_status: int = 0
    ticks: int = 0
    non_ok_ticks_reachable: int = 0
    non_ok_ticks_reachable_max: int = 0
    max_tick_backbone_mm: float = 0.0
    max_tick_cable_mm: float = 0.0
    max_tick_bending_rad: float = 0.0
    branch_flips: int = 0
    return_travel_mm: float = 0.0
    limit_cable_mm: float = 0.0
    limit_bending_rad: float = 0.0
    bound_backbone_mm: float = 0.0
    time_us: dict = field(default_factory=dict)
    _times: list = field(default_factory=list, repr=False)

    @property
    def success_rate(self) -> float:
        return self.succeeded / self.cases if self.cases else float("nan")

    def as_dict(self) -> dict:
        d = {k: v for k, v in asdict(self).items() if not k.startswith("_")}
        d["success_rate"] = self.success_rate
        return d


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Flags of `pdq-bench robustness`."""
    p.add_argument(
        "--robots",
        nargs="+",
        default=list(DEFAULT_ROBOTS),
        metavar="NAME",
        help="robot files of robots/ (default: %(default)s)",
    )
    p.add_argument(
        "--families",
        nargs="+",
        default=list(FAMILIES),
        choices=FAMILIES,
        help="case families to run (default: all)",
    )
    p.add_argument(
        "--cases",
        type=int,
        default=1000,
        help="far jumps per robot and start, and nearby starts per robot (default 1000)",
    )
    p.add_argument("--directions", type=int, default=24, help="phi-free departure directions (default 24)")
    p.add_argument("--seed", type=int, default=1, help="seed of every random family (default 1)")
    p.add_argument("--json", type=Path, metavar="PATH", help="write every record as JSON to PATH")


def run(args: argparse.Namespace) -> int:
    """Runs the chosen families on the chosen robots; prints the table, writes --json."""
    if args.cases < 1 or args.directions < 1:
        raise BenchOptionsError(f"--cases {args.cases}, --directions {args.directions}: both must be >= 1")
    records = []
    for name in args.robots:
        robot = load_robot(REPO_ROBOTS / f"{name}.toml")
        for family in args.families:
            _log.info("%s: %s ...", name, family)
            records.append(_run_family(family, robot, args))
    _print_table(records)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps([r.as_dict() for r in records], indent=2) + "\n")
        _log.info("wrote %s", args.json)
    return 0


def _run_family(family: str, robot: RobotModel, args: argparse.Namespace) -> FamilyRecord:
    rec = FamilyRecord(family, robot.robot_id)
    rng = np.random.default_rng(args.seed)
    if family in ("far_straight", "far_warm", "nearby"):
        _single_solves(family, robot, rng, args.cases, rec)
    else:
        cap_s = TrackerOptions().max_dt_s  # one answer may spend what holding answers left unused
        rec.limit_cable_mm = robot.motion.max_cable_speed_mm_s * cap_s
        rec.limit_bending_rad = robot.motion.max_bending_speed_rad_s * cap_s
        rec.bound_backbone_mm = backbone_bound_mm(robot, cap_s)
        if family == "departures":
            streams = list(cases.phi_free_departures(robot, args.directions))
        elif family == "figure_eight":
            streams = [cases.centre_figure_eight(robot)]
        else:
            streams = list(cases.unreachable_episodes(robot))
        _tick_streams(robot, streams, rec)
    rec.time_us = percentiles(rec._times).as_dict()
    return rec


def _single_solves(
    family: str, robot: RobotModel, rng: np.random.Generator, count: int, rec: FamilyRecord
) -> None:
    solver = IkSolver(robot)
    tol = solver.options.tol_constraint
    for k in range(count):
        goal = random_configuration(robot, rng)
        target = cases.tip_pose_of(robot, goal)
        if family == "far_straight":
            solver.reset()
        elif family == "far_warm":
            solver.reset(random_configuration(robot, rng))
        else:
            sigma = (0.05, 0.1, 0.2, 0.3)[k % 4]
            solver.reset(cases.clipped(robot, goal + rng.normal(scale=sigma, size=goal.size)))
        t0 = time.perf_counter_ns()
        result = solver.solve(target)
        rec._times.append((time.perf_counter_ns() - t0) / 1e3)
        x = np.array(result.configuration())
        ok = result.status == SolveStatus.OK
        rec.cases += 1
        rec.succeeded += status_is_true(robot, x, target, True, tol)
        rec.wrong_status += not status_is_true(robot, x, target, ok, tol)
        rec.wrong_status += result.status == SolveStatus.UNREACHABLE  # every pose here is reachable


def _settled(robot: RobotModel, pose: np.ndarray) -> Tracker:
    """A tracker brought from the straight robot to ``pose`` and held there until OK."""
    tracker = streaming_tracker(robot, DEADLINE_NS)
    tracker.reset()
    for _ in range(SETTLE_TICKS):
        if tracker.answer(pose, TICK_S).code == SolveStatus.OK:
            return tracker
    raise RuntimeError(f"{robot.robot_id}: did not settle on {pose.tolist()} in {SETTLE_TICKS} ticks")


def _tick_streams(robot: RobotModel, streams: list[cases.TickCase], rec: FamilyRecord) -> None:
    # as in the server: no automatic collection while streaming (it collects when idle)
    enabled = gc.isenabled()
    gc.disable()
    try:
        _streams(robot, streams, rec)
    finally:
        if enabled:
            gc.enable()
        gc.collect()


def _streams(robot: RobotModel, streams: list[cases.TickCase], rec: FamilyRecord) -> None:
    mover = Mover(robot)
    settled: dict[bytes, tuple[float, ...]] = {}
    for case in streams:
        key = case.settle.tobytes()
        if key not in settled:
            settled[key] = _settled(robot, case.settle).published
        tracker = streaming_tracker(robot, DEADLINE_NS)
        tracker.reset(settled[key])
        _one_stream(robot, tracker, mover, case, rec)


def _one_stream(
    robot: RobotModel, tracker: Tracker, mover: Mover, case: cases.TickCase, rec: FamilyRecord
) -> None:
    tol = tracker.solver.options.tol_constraint
    prev = np.array(tracker.published)
    non_ok, before_episode, code, motion = 0, None, int(SolveStatus.OK), Motion.ARRIVED
    for k, target in enumerate(case.targets):
        t0 = time.perf_counter_ns()
        answer = tracker.answer(target, TICK_S)
        rec._times.append((time.perf_counter_ns() - t0) / 1e3)
        x = np.array(tracker.published)
        code, motion = answer.code, answer.motion
        rec.ticks += 1
        rec.wrong_status += not status_is_true(robot, x, target, code == SolveStatus.OK, tol)
        backbone, cable, bend = mover.move(prev, x)
        rec.max_tick_backbone_mm = max(rec.max_tick_backbone_mm, backbone)
        rec.max_tick_cable_mm = max(rec.max_tick_cable_mm, cable)
        rec.max_tick_bending_rad = max(rec.max_tick_bending_rad, bend)
        non_ok += bool(case.reachable[k] and code != SolveStatus.OK)
        if k + 1 < len(case.targets) and case.reachable[k] and not case.reachable[k + 1]:
            before_episode = x.copy()
        if k == case.back_at and before_episode is not None:
            # back at the pose it left: on the branch it left (a small travel), or flipped
            travel = float(np.max(np.abs(mover.cables_mm(x) - mover.cables_mm(before_episode))))
            rec.return_travel_mm = max(rec.return_travel_mm, travel)
            rec.branch_flips += travel > FLIP_CABLE_MM
        prev = x
    rec.cases += 1
    rec.succeeded += code == SolveStatus.OK and motion == Motion.ARRIVED
    rec.non_ok_ticks_reachable += non_ok
    rec.non_ok_ticks_reachable_max = max(rec.non_ok_ticks_reachable_max, non_ok)


def _print_table(records: list[FamilyRecord]) -> None:
    head = (
        f"{'robot':<10}{'family':<14}{'cases':>7}{'success':>9}{'wrong':>6}{'t p50 us':>10}{'p99':>9}"
        f"{'max':>10}{'non-OK':>8}{'max/case':>9}{'backbone':>10}{'cable':>8}{'bend':>8}{'flips':>6}"
    )
    print(head)
    for r in records:
        t = r.time_us
        print(
            f"{r.robot:<10}{r.family:<14}{r.cases:>7}{100 * r.success_rate:>8.2f}%{r.wrong_status:>6}"
            f"{_f(t.get('p50')):>10}{_f(t.get('p99')):>9}{_f(t.get('max')):>10}"
            f"{r.non_ok_ticks_reachable:>8}{r.non_ok_ticks_reachable_max:>9}"
            f"{r.max_tick_backbone_mm:>10.4f}{r.max_tick_cable_mm:>8.4f}{r.max_tick_bending_rad:>8.4f}"
            f"{r.branch_flips:>6}"
        )
    print(
        f"per-tick limits: cable = max_cable_speed x {1e3 * TrackerOptions().max_dt_s:g} ms, bend = "
        "max_bending_speed x the same (the tracker's max_dt_s: a step may spend what a holding "
        "answer left); backbone bound = n x bend limit x L"
    )


def _f(v: float | None) -> str:
    return "n/a" if v is None else f"{v:.1f}"
