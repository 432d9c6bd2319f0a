"""`pdq-bench loop`: the 1 kHz server loop over Zenoh, measured end to end.

Starts `pdq-server` as a child process on a free loopback port, waits for its
liveliness token, primes the route with a few closed-loop targets, then streams the
paper's circle at ``--rate`` for ``--seconds`` from a paced client in this process and
stops the server with SIGTERM. Reported:

* tick lateness: the server's own whole-run figure (its --stats-json), idle ticks
  before the stream and the short drain after it included;
* receive-to-publish: the server's whole-run figure, from taking a target off the
  transport to the return of the solution's publish;
* round trip: client send to client receipt of the solution, per answered target;
* accounting of the measured targets: sent, answered, superseded (listed by a later
  solution), rejected, lost (none of these), missed (answered DEADLINE_MISSED), and
  the server's deadline misses by cause (gc / solver / scheduling).

The load average is printed before and after: on a shared machine the figures say as
much about the neighbours as about the server.

``--compare-rerun`` runs the measurement with the server's ``--rerun off`` and with every
frame recorded to an .rrd file in a temporary folder, ``--pairs`` times each in
alternating order, and prints both side by side (pooled over the pairs) with the on/off
ratios of tick-lateness p99 and of deadline misses (issue 6's target: both within 10 %,
and no frame dropped at 1 kHz; see bench_rerun.py). Its JSON holds both results under
``off`` and ``on`` (each as above), every run under ``runs``, plus ``frames_recorded``
and ``frames_dropped``.

``--compare-echo`` runs the same client first against bench_echo.py (a process that
answers each target with the compiled codec and one publish, no solver, no loop), then
against pdq-server: the echo's round trip is what Zenoh and the operating system cost on
this machine, the difference is what the server adds. JSON: ``echo`` and ``server``.

``--link-delay-ms D [--link-jitter-ms J]`` puts a DelayLink (pdqik.common.delay_link) between the
client and the server (every run of the modes above): each chunk delayed by D ms ± J ms in each
direction, order kept. The link asked for and the one-way delays it measured are under ``link``.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from pdqik.bench import rerun as bench_rerun
from pdqik.bench.errors import BenchError, BenchOptionsError
from pdqik.bench.figures import percentiles
from pdqik.bench.loop_client import BenchClient, Received
from pdqik.bench.loop_report import echo_report, report
from pdqik.common.clock import PeriodicSchedule, sleep_until, spin_ns_from_us
from pdqik.common.delay_link import DelayLink
from pdqik.common.link_shape import LinkError, add_link_arguments, link_shape_from_args
from pdqik.common.processes import free_loopback_port, stop_child
from pdqik.common.target_paths import circle
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.server.core.errors import ServerError
from pdqik.server.core.robot import load_robot

_log = logging.getLogger("pdqik.bench")

DEFAULT_ROBOT = Path(__file__).resolve().parents[1] / "robots" / "paper3.toml"
PRIME_TARGETS = 5
DRAIN_S = 0.5


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of `pdq-bench loop`."""
    parser.add_argument("--seconds", type=float, default=60.0, help="measured stream length, s")
    parser.add_argument("--rate", type=float, default=1000.0, help="target rate (and server tick rate), Hz")
    parser.add_argument("--json", type=Path, default=None, metavar="PATH", help="write the results here")
    parser.add_argument("--robot", type=Path, default=DEFAULT_ROBOT, metavar="FILE", help="robot file")
    parser.add_argument("--lap-s", type=float, default=4.0, help="time for one lap of the circle, s")
    parser.add_argument(
        "--client-spin-us", type=float, default=100.0, help="busy-wait of the client before each send, us"
    )
    parser.add_argument(
        "--client-wait",
        choices=("callback", "thread", "poll"),
        default="callback",
        help="client stamps its replies in Zenoh's receive callback, in a thread "
        "blocked in recv(), or busy-polls after each send until its reply "
        "(or the next send) (default %(default)s)",
    )
    parser.add_argument(
        "--server-arg",
        action="append",
        default=[],
        metavar="ARG",
        help="extra pdq-server argument, repeatable (e.g. --server-arg=--cpu=1)",
    )
    parser.add_argument(
        "--idle-latency-us",
        default="0",
        metavar="US|off",
        help="the PM QoS request of the server (and of the echo process), see "
        "pdq-server --help (default %(default)s)",
    )
    parser.add_argument(
        "--startup-timeout-s",
        type=float,
        default=60.0,
        help="how long to wait for the server's liveliness token, s",
    )
    parser.add_argument(
        "--plot",
        type=Path,
        default=None,
        metavar="PNG",
        help="with --compare-rerun: draw the share of ticks later than x, off against on, to this PNG",
    )
    parser.add_argument(
        "--pairs",
        type=int,
        default=1,
        metavar="N",
        help="with --compare-rerun: pairs of runs, in alternating order "
        "(off-on, on-off, ...), pooled (default %(default)s)",
    )
    add_link_arguments(parser)
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument(
        "--compare-rerun",
        action="store_true",
        help="run with Rerun off and on (every frame saved to an .rrd in a "
        "temporary folder), --pairs times each, and compare",
    )
    mode.add_argument(
        "--compare-echo",
        action="store_true",
        help="run twice, first against an echo process (the same hot path "
        "without solver or loop: the transport floor), then against "
        "pdq-server, and compare",
    )


def _circle_poses(robot_file: Path, rate_hz: float, lap_s: float) -> list[Pose]:
    length = load_robot(robot_file).total_length_mm
    points = max(8, round(rate_hz * lap_s))
    step = 2.0 * np.pi * 0.12 * length / points
    path = circle(length, step)
    return [Pose(tuple(r[:3]), tuple(r[3:])) for r in path.poses()[:-1]]


def _stream(
    client: BenchClient, poses: list[Pose], args: argparse.Namespace, first_sequence: int
) -> dict[int, int]:
    """Sends targets on absolute deadlines for args.seconds; returns sequence -> send ns."""
    spin_ns = spin_ns_from_us(args.client_spin_us)
    schedule = PeriodicSchedule(args.rate)
    count = round(args.seconds * args.rate)
    sent: dict[int, int] = {}
    seq = first_sequence
    poll = args.client_wait == "poll"
    for i in range(count):
        sleep_until(schedule.next_deadline_ns, spin_ns)
        schedule.advance(time.monotonic_ns())
        expected = client.replies_so_far() + 1
        sent[seq] = client.send(seq, poses[i % len(poses)])
        seq += 1
        if poll:  # wait for this reply, but never past the spin window of the next send
            client.poll_replies(expected, schedule.next_deadline_ns - spin_ns - 100_000)
    return sent


def _prime(client: BenchClient, poses: list[Pose]) -> None:
    """A few closed-loop targets so that routes exist before measuring."""
    for seq in range(1, PRIME_TARGETS + 1):
        before = client.replies_so_far()
        client.send(seq, poses[0])
        client.wait_replies(before + 1, timeout_s=2.0)


def _account(received: Received, sent: dict[int, int]) -> tuple[dict, list[float]]:
    answered: set[int] = set()
    superseded: set[int] = set()
    missed = 0
    round_trip_us: list[float] = []
    for stamp, sol in received.solutions:
        if sol.sequence not in sent:
            continue
        answered.add(sol.sequence)
        round_trip_us.append((stamp - sol.client_send_time_ns) / 1000.0)
        superseded.update(s for s in sol.superseded_sequences if s in sent)
        if sol.status == WireStatus.DEADLINE_MISSED:
            missed += 1
    rejected = {e.sequence for e in received.errors if e.HasField("sequence") and e.sequence in sent}
    accounted = answered | superseded | rejected
    targets = {
        "sent": len(sent),
        "answered": len(answered),
        "superseded": len(superseded - answered),
        "rejected": len(rejected),
        "lost": len(sent) - len(accounted),
        "missed": missed,
        "undecodable_replies": received.undecodable,
    }
    return targets, round_trip_us


def _start_server(
    args: argparse.Namespace, port: int, stats: Path, log, extra: list[str], echo: bool = False
) -> subprocess.Popen:
    common = [
        "--robot",
        str(args.robot),
        "--listen",
        f"tcp/127.0.0.1:{port}",
        "--stats-json",
        str(stats),
        "--idle-latency-us",
        str(args.idle_latency_us),
    ]
    if echo:
        cmd = [sys.executable, "-m", "pdqik.bench.echo", *common]
    else:
        cmd = [
            sys.executable,
            "-m",
            "pdqik.server.runtime.app",
            *common,
            "--rate",
            f"{args.rate:g}",
            "--log-every-s",
            "0",
            *args.server_arg,
            *extra,
        ]
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)


def _stop_server(proc: subprocess.Popen) -> float:
    """SIGTERM, wait; returns the seconds it took (kills after 10 s)."""
    t0 = time.monotonic()
    stop_child(proc, timeout_s=10.0)
    return time.monotonic() - t0


def _measure(args: argparse.Namespace, tmp: Path, echo: bool = False) -> dict:
    """One run (see measure_raw): its figures."""
    return measure_raw(args, tmp, [], echo)[0]


def measure_raw(
    args: argparse.Namespace, tmp: Path, server_extra: Sequence[str] = (), echo: bool = False
) -> tuple[dict, list[float]]:
    """One run: server (with ``server_extra`` flags; the echo process when ``echo``),
    priming, the paced stream; returns the figures and the round-trip samples, us."""
    port, stats_path, log_path = free_loopback_port(), tmp / "server-stats.json", tmp / "server.log"
    poses = _circle_poses(args.robot, args.rate, args.lap_s)
    robot_id = load_robot(args.robot).robot_id
    load_before = os.getloadavg()
    shape = link_shape_from_args(args)
    link = DelayLink(f"tcp/127.0.0.1:{port}", shape) if shape is not None else None
    with open(log_path, "wb") as log:
        proc = _start_server(args, port, stats_path, log, list(server_extra), echo)
        client = None
        try:
            endpoint = link.endpoint if link is not None else f"tcp/127.0.0.1:{port}"
            client = BenchClient(robot_id, endpoint, receive=args.client_wait)
            if not client.wait_alive(args.startup_timeout_s, lambda: proc.poll() is None):
                raise RuntimeError("the server did not declare its liveliness token")
            _prime(client, poses)
            sent = _stream(client, poses, args, PRIME_TARGETS + 1)
            time.sleep(DRAIN_S)
        finally:
            received = client.close() if client is not None else Received()
            stop_s = _stop_server(proc)
            if link is not None:
                link.close()
    server_log = log_path.read_text(encoding="utf-8", errors="replace")
    if not stats_path.exists():
        raise RuntimeError(f"the server wrote no statistics; its output:\n{server_log}")
    stats = json.loads(stats_path.read_text(encoding="utf-8"))
    targets, round_trip_us = _account(received, sent)
    robot_stats = stats["robots"][robot_id]
    histograms = {**stats.get("histograms", {}), **robot_stats.get("histograms", {})}
    return {
        "seconds": args.seconds,
        "rate_hz": args.rate,
        "robot": robot_id,
        "tick_lateness_us": stats["tick_lateness_us"],
        "ticks_later_than_us": stats.get("ticks_later_than_us", {}),
        "tick_lateness_serving_us": stats.get("tick_lateness_serving_us", {}),
        "serving_ticks_later_than_us": stats.get("serving_ticks_later_than_us", {}),
        "late_ticks": stats.get("late_ticks", {}),
        "receive_to_publish_us": robot_stats["receive_to_publish_us"],
        "round_trip_us": percentiles(round_trip_us),
        "solve_time_us": robot_stats["solve_time_us"],
        "targets": targets,
        "misses_by_cause": {
            "gc": robot_stats["counters"]["missed_gc"],
            "solver": robot_stats["counters"]["missed_solver"],
            "scheduling": robot_stats["counters"]["missed_scheduling"],
        },
        "server": {
            "counters": robot_stats["counters"],
            "ticks": stats["ticks"],
            "ticks_skipped": stats["ticks_skipped"],
            "phase_shifts": stats["phase_shifts"],
            "gc": stats["gc"],
            "realtime": stats["realtime"],
            "exit_code": proc.returncode,
            "stop_s": stop_s,
        },
        "viewer": stats.get("viewer") or {},
        "idle_latency": stats.get("idle_latency") or {},
        "link": link.stats() if link is not None else None,
        "machine": {
            "cpus": os.cpu_count(),
            "loadavg_before": list(load_before),
            "loadavg_after": list(os.getloadavg()),
        },
        "histograms": histograms,
    }, round_trip_us


def _compare_echo(args: argparse.Namespace, tmp: Path) -> dict:
    """Two runs with the same client: the echo process, then pdq-server."""
    (tmp / "echo").mkdir()
    (tmp / "server").mkdir()
    load_before = os.getloadavg()
    echo = _measure(args, tmp / "echo", echo=True)
    server = _measure(args, tmp / "server")
    added = {q: server["round_trip_us"][q] - echo["round_trip_us"][q] for q in ("p50", "p99")}
    return {
        "echo": echo,
        "server": server,
        "round_trip_added_by_server_us": added,
        "machine": {
            "cpus": os.cpu_count(),
            "loadavg_before": list(load_before),
            "loadavg_after": list(os.getloadavg()),
        },
    }


def _check_options(args: argparse.Namespace) -> None:
    """Raises BenchOptionsError for flags that do not go together or a value out of range."""
    if not args.seconds > 0 or not args.rate > 0 or args.pairs < 1:
        raise BenchOptionsError(
            f"--seconds ({args.seconds}) and --rate ({args.rate}) must be > 0 and --pairs ({args.pairs}) >= 1"
        )
    if not args.compare_rerun and (args.pairs != 1 or args.plot is not None):
        raise BenchOptionsError("--pairs and --plot belong to --compare-rerun; add it, or drop them")
    try:
        link_shape_from_args(args)
    except LinkError as exc:
        raise BenchOptionsError(str(exc)) from None


def run(args: argparse.Namespace) -> int:
    """Runs the benchmark (once, or off and on with --compare-rerun); returns 0, or 1 when it
    could not measure.

    Raises:
        BenchOptionsError: flags that do not go together or a value out of range (a usage error).
    """
    _check_options(args)
    with tempfile.TemporaryDirectory(prefix="pdq-bench-loop-") as tmp:
        try:
            if args.compare_rerun:
                result = bench_rerun.compare(args, Path(tmp), measure_raw, bench_rerun.print_progress)
            elif args.compare_echo:
                result = _compare_echo(args, Path(tmp))
            else:
                result = _measure(args, Path(tmp))
        except RuntimeError as exc:
            _log.error("%s", exc)
            return 1
    if args.compare_rerun:
        print(report(result["off"]) + "\n" + report(result["on"]))
        print(bench_rerun.report(result))
    elif args.compare_echo:
        print(report(result["echo"]) + "\n" + report(result["server"]))
        print(echo_report(result))
    else:
        print(report(result))
    if args.json is not None:  # before the plot: a plot that fails must not lose the figures
        args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    if args.compare_rerun and args.plot is not None:
        try:
            print(f"  plot: {bench_rerun.plot_lateness(result, args.plot)}")
        except (BenchError, ServerError, OSError) as exc:
            _log.error("no plot: %s", exc)
            return 1
    return 0
