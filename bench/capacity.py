"""`pdq-bench capacity`: how many robots at R Hz one deployment serves, measured at the server.

    pdq-bench capacity [--layout single|workers|both] [--robots 1,2,4,...] [--rate 1000]
                       [--seconds 5] [--json PATH]

For each N of --robots (until a step fails), a fresh deployment of N copies of the robot
(capacity_deploy.py: one pdq-server, or one per robot behind a pdq-router) is steered by one
generator process (capacity_generator.py: one Zenoh session, one paced sender, Targets encoded
ahead, a few us each) at --rate per robot for --seconds. A step holds when misses (answers
DEADLINE_MISSED or EXPIRED, and lost Targets) are at most --miss-threshold of the Targets sent,
superseded ones at most --superseded-threshold, the generator kept its pace (skipped at most
SKIP_THRESHOLD of its slots) and the accounting closes and agrees with the server's own counters.
The largest N that holds is the layout's capacity. Per step it reports the fates, the round
trip, the server's CPU per answer and share of the machine (its processes' own CPU time from
/proc, its answers from its --stats-json), the generator's cost per Target and share, and the
machine's busy and stolen CPU, so that a reader sees who saturated. With --layout both, each N
runs once per layout, one after the other, so that both meet the same machine.
"""

from __future__ import annotations

import argparse
import logging
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from pdqik.bench.capacity_accounting import account, server_agreement, totals
from pdqik.bench.capacity_deploy import LAYOUTS, PER_ROBOT, Deployment
from pdqik.bench.capacity_generator import Generator, GeneratorCost, RobotLog
from pdqik.bench.capacity_report import print_header, print_step, print_summary
from pdqik.bench.errors import BenchError, BenchOptionsError
from pdqik.bench.figures import write_figures
from pdqik.bench.proc_stats import MachineCpu, machine_cpu
from pdqik.client.loadtest.runner import write_robot_files
from pdqik.common.progress import Progress
from pdqik.common.statistics import histogram_percentiles
from pdqik.common.target_paths import circle
from pdqik.proto.pose import Pose

_log = logging.getLogger("pdqik.bench")

DEFAULT_ROBOT = Path(__file__).resolve().parents[1] / "robots" / "paper3.toml"
DEFAULT_COUNTS = (1, 2, 4, 6, 8, 10, 12, 14, 16)
MAX_ROBOTS = 64
MAX_SECONDS = 600.0
#: A step in which the generator skipped more than this share of its slots measured the generator.
SKIP_THRESHOLD = 0.001
#: The path: the paper's circle, STEP_MM between two Targets of a robot (10 mm/s at 1 kHz, as
#: pdq-loadtest: within the paper robot's motion limits, so that the robot tracks it, answered OK).
STEP_MM = 0.01


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of `pdq-bench capacity`."""
    p.add_argument(
        "--layout",
        choices=(*LAYOUTS, "both"),
        default="single",
        help="single: one pdq-server for every robot; workers: pdq-server --workers (one worker "
        "per robot behind a pdq-router); both: each N in both, one after the other (default single)",
    )
    p.add_argument(
        "--robots",
        type=_counts,
        default=DEFAULT_COUNTS,
        metavar="N,N,...",
        help=f"robot counts to try, rising, until one fails (default {','.join(map(str, DEFAULT_COUNTS))})",
    )
    p.add_argument(
        "--rate", type=float, default=1000.0, help="Targets per second and robot, Hz (default 1000)"
    )
    p.add_argument("--seconds", type=float, default=5.0, help="measured length of each step, s (default 5)")
    p.add_argument(
        "--workers",
        default=PER_ROBOT,
        metavar="robots|auto|K",
        help="--workers of the workers layout: robots = one per robot, auto = one per CPU, or K "
        "(default robots)",
    )
    p.add_argument(
        "--robot", type=Path, default=DEFAULT_ROBOT, metavar="FILE", help="robot file (default paper3)"
    )
    p.add_argument(
        "--phases",
        type=int,
        default=1,
        metavar="K",
        help="send the robots in K groups spread evenly over each period (1: all at its start, "
        "back to back, the cheapest for the generator; a count above N: every robot at its own "
        "moment, as independent devices arrive; each wake-up costs the generator CPU) (default 1)",
    )
    p.add_argument(
        "--generator-fifo",
        type=int,
        default=0,
        metavar="P",
        help="run the generator's sender thread under SCHED_FIFO at priority P, so that other "
        "load on the machine does not make it skip slots (it sleeps between phases; 0: off, the "
        "default; reported, not required)",
    )
    p.add_argument(
        "--miss-threshold",
        type=float,
        default=0.001,
        help="a step holds while (misses + lost) / sent <= this (default 0.001 = 0.1%%)",
    )
    p.add_argument(
        "--superseded-threshold",
        type=float,
        default=0.01,
        help="... and superseded / sent <= this (default 0.01 = 1%%)",
    )
    p.add_argument("--keep-going", action="store_true", help="run every count even after one fails")
    p.add_argument(
        "--server-arg",
        action="append",
        default=[],
        metavar="ARG",
        help="extra pdq-server flag for every deployment, repeatable (e.g. --server-arg=--busy-hold-s=0)",
    )
    p.add_argument(
        "--startup-timeout-s",
        type=float,
        default=120.0,
        help="how long a deployment may take to serve every robot, s (default 120)",
    )
    p.add_argument("--json", type=Path, default=None, metavar="PATH", help="write every step's figures here")


def _counts(text: str) -> tuple[int, ...]:
    try:
        counts = tuple(int(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a list of counts such as 1,2,4,8") from None
    if not counts or any(not 1 <= n <= MAX_ROBOTS for n in counts) or list(counts) != sorted(set(counts)):
        raise argparse.ArgumentTypeError(f"{text!r}: rising counts in 1..{MAX_ROBOTS}, e.g. 1,2,4,8")
    return counts


def _check(args: argparse.Namespace) -> None:
    if not 0 < args.seconds <= MAX_SECONDS:
        raise BenchOptionsError(f"--seconds {args.seconds:g} is outside (0, {MAX_SECONDS:g}]")
    if not 0 < args.rate <= 20_000:
        raise BenchOptionsError(f"--rate {args.rate:g} is outside (0, 20000] Hz")
    if not (0 <= args.miss_threshold <= 1 and 0 <= args.superseded_threshold <= 1):
        raise BenchOptionsError("--miss-threshold and --superseded-threshold are shares in [0, 1]")
    if not 1 <= args.phases <= 1000 or not 0 <= args.generator_fifo <= 99:
        raise BenchOptionsError(
            f"--phases {args.phases} (1..1000) or --generator-fifo {args.generator_fifo} (0..99)"
        )
    if args.workers not in (PER_ROBOT, "auto") and not (args.workers.isdigit() and int(args.workers) >= 1):
        raise BenchOptionsError(f"--workers {args.workers!r}: pass robots, auto or a count >= 1")


def _poses(robot_file: Path) -> list[Pose]:
    from pdqik.server.core.robot import load_robot  # the robot file only

    path = circle(load_robot(robot_file).total_length_mm, STEP_MM)
    return [Pose(tuple(r[:3]), tuple(r[3:])) for r in path.poses()[:-1]]


@dataclass(frozen=True, slots=True)
class _Run:
    """What one step measured, before any figure is made of it."""

    logs: list[RobotLog]
    epoch_ns: int
    stats: dict
    exit_code: int | None
    processes: dict[str, int]
    server_cpu: tuple[dict, dict]
    machine: MachineCpu
    load: tuple[float, float, float]
    cost: GeneratorCost


def _measure(
    layout: str, files: list[Path], poses: list[Pose], args: argparse.Namespace, folder: Path
) -> _Run:
    """A fresh deployment of ``files`` in ``layout``, steered for args.seconds, then stopped."""
    with Deployment(layout, files, folder, workers=args.workers, extra=args.server_arg) as deployment:
        generator = Generator(
            deployment.endpoint,
            [f.stem for f in files],
            poses,
            args.rate,
            phases=args.phases,
            open_timeout_s=args.startup_timeout_s,
        )
        try:
            generator.wait_alive(args.startup_timeout_s, deployment.running)
            processes = deployment.processes()
            generator.prime()
            load, machine0, server0 = os.getloadavg(), machine_cpu(), deployment.cpu(processes)
            cost = generator.run(args.seconds, args.generator_fifo)
            machine, server1 = machine_cpu().minus(machine0), deployment.cpu(processes)
        except BenchError as exc:
            raise BenchError(
                f"{layout} with {len(files)} robot(s): {exc}; its log: {deployment.log()[-1500:]}"
            ) from None
        finally:
            logs = generator.close()
        stats = deployment.stop()
    epoch = generator.streams[0].epoch_ns
    return _Run(logs, epoch, stats, deployment.exit_code, processes, (server0, server1), machine, load, cost)


def run_step(
    layout: str, files: list[Path], poses: list[Pose], args: argparse.Namespace, folder: Path
) -> dict:
    """One step of the ramp: its figures and verdict."""
    run = _measure(layout, files, poses, args, folder)
    fates = [account(log, run.epoch_ns) for log in run.logs]
    robots = run.stats.get("robots", {})
    wall_s = run.cost.wall_s
    primed = {f.robot_id: f.primed["answered"] for f in fates}
    server = _server_figures(robots, primed, run.processes, *run.server_cpu, wall_s)
    generator = run.cost.as_dict()
    busy = run.machine.busy_s / wall_s
    step = {
        "layout": layout,
        "robots": len(files),
        "rate_hz": args.rate,
        "seconds": args.seconds,
        **totals(fates).as_dict(),
        "per_robot": [f.as_dict() for f in fates],
        "server_agreement": {
            f.robot_id: server_agreement(f, robots.get(f.robot_id, {}).get("counters", {})) for f in fates
        },
        "server": server,
        "generator": generator,
        "machine": {
            "cpus": os.cpu_count(),
            "loadavg_before": list(run.load),
            "loadavg_after": list(os.getloadavg()),
            "busy_cores": busy,
            "steal_cores": run.machine.steal_s / wall_s,
            # what neither side used: other processes (on a shared machine, its neighbours)
            "other_cores": busy - server["cores_total"] - generator["cpu_share_cores"],
        },
        "deployment_exit_code": run.exit_code,
    }
    judge(step, args)
    return step


def _server_figures(
    robots: dict, primed: dict[str, int], processes: dict, before: dict, after: dict, wall_s: float
) -> dict:
    """The server side's own figures over the run: its answers (but for the ``primed`` ones
    the generator saw), CPU and latencies."""
    cpu = {
        role: (after[role] - before[role])
        if after.get(role) is not None and before.get(role) is not None
        else None
        for role in processes
    }
    total = sum(v for v in cpu.values() if v is not None)
    answered = sum(r.get("counters", {}).get("answered", 0) - primed.get(rid, 0) for rid, r in robots.items())
    counters = [r.get("counters", {}) for r in robots.values()]
    r2p = histogram_percentiles(
        [r["histograms"]["receive_to_publish"] for r in robots.values() if "histograms" in r]
    )
    return {
        "answered": answered,
        "cpu_s": cpu,
        "cpu_s_total": total,
        "cpu_us_per_answer": 1e6 * total / answered if answered > 0 else None,
        "cores": {role: (v / wall_s if v is not None else None) for role, v in cpu.items()},
        "cores_total": total / wall_s,
        "receive_to_publish_us": r2p.as_dict(),
        "missed_by_cause": {
            k: sum(c.get(f"missed_{k}", 0) for c in counters) for k in ("gc", "solver", "scheduling")
        },
    }


def judge(step: dict, args: argparse.Namespace) -> None:
    """Adds the step's shares, whether it holds and, if not, why."""
    t = step["targets"]
    sent = max(1, t["sent"])
    step["miss_fraction"] = (t["missed"] + t["lost"]) / sent
    step["superseded_fraction"] = t["superseded"] / sent
    step["skipped_fraction"] = t["skipped"] / max(1, t["sent"] + t["skipped"])
    agrees = all(a["agrees"] for a in step["server_agreement"].values())
    why = []
    if step["miss_fraction"] > args.miss_threshold:
        why.append(f"misses {100 * step['miss_fraction']:.2f} % > {100 * args.miss_threshold:g} %")
    if step["superseded_fraction"] > args.superseded_threshold:
        why.append(
            f"superseded {100 * step['superseded_fraction']:.2f} % > {100 * args.superseded_threshold:g} %"
        )
    if step["skipped_fraction"] > SKIP_THRESHOLD:
        why.append(f"the generator fell behind (skipped {100 * step['skipped_fraction']:.2f} % of its slots)")
    if not step["closes"]:
        why.append("the accounting does not close")
    if not agrees:
        why.append("the server's counters disagree")
    step["consistent"] = step["closes"] and agrees
    step["holds"] = not why
    step["why_not"] = why


def _layouts(choice: str) -> tuple[str, ...]:
    return LAYOUTS if choice == "both" else (choice,)


def run_capacity(args: argparse.Namespace) -> dict:
    """Every step of the ramp; returns the figures (``steps``, ``largest_holding`` per layout)."""
    _check(args)
    layouts = _layouts(args.layout)
    poses = _poses(args.robot)
    steps: list[dict] = []
    going = dict.fromkeys(layouts, True)
    with tempfile.TemporaryDirectory(prefix="pdq-bench-capacity-") as tmp:
        files = write_robot_files(Path(tmp), max(args.robots), args.robot)
        print_header(args, layouts, os.getloadavg())
        with Progress(len(args.robots) * len(layouts), "pdq-bench capacity", unit="step") as bar:
            for count in args.robots:
                for layout in layouts:
                    if not going[layout]:
                        bar.advance(1)
                        continue
                    bar.note(f"{layout} x {count}")
                    step = run_step(layout, files[:count], poses, args, Path(tmp))
                    steps.append(step)
                    print_step(step)
                    going[layout] = step["holds"] or args.keep_going
                    bar.advance(1)
                if not any(going.values()):
                    break
    largest = {
        layout: max((s["robots"] for s in steps if s["layout"] == layout and s["holds"]), default=None)
        for layout in layouts
    }
    return {
        "config": _config(args),
        "steps": steps,
        "largest_holding": largest,
        "thresholds": {
            "miss": args.miss_threshold,
            "superseded": args.superseded_threshold,
            "skipped": SKIP_THRESHOLD,
        },
    }


def _config(args: argparse.Namespace) -> dict:
    """What was asked for (with the JSON: enough to run it again)."""
    names = ("layout", "robots", "rate", "seconds", "phases", "workers", "server_arg", "generator_fifo")
    return {"robot": str(args.robot), **{name: getattr(args, name) for name in names}}


def run(args: argparse.Namespace) -> int:
    """Entry point of the sub-command: 0 when every step's accounting closes and agrees with the
    server's counters, 1 when one does not or a deployment failed."""
    try:
        figures = run_capacity(args)
    except BenchError as exc:
        if isinstance(exc, BenchOptionsError):
            raise
        _log.error("%s", exc)
        return 1
    print_summary(figures)
    write_figures(args.json, figures)
    return 0 if all(s["consistent"] for s in figures["steps"]) else 1
