"""`pdq-server`: the process that serves one or more robots over Zenoh at haptic rate.

    pdq-server --robot robots/paper3.toml [--robot robots/uniform4.toml ...]
               [--rate 1000] [--deadline-us 1000] [--listen tcp/127.0.0.1:7447]
               [--rerun off|spawn|connect [URL]|serve|save FILE.rrd]

Start-up order matters for clients: open the session, refuse to start when another server
already serves one of the robots (single_server.py), declare every robot's subscriber,
publishers and queryables, warm each solver up through the whole answer
path, start the live viewer's logger process (when --rerun is not off), apply the
optional CPU affinity / SCHED_FIFO, freeze the garbage collector, and only then declare
the liveliness tokens ``<prefix>/<robot>/alive``. SIGINT and SIGTERM stop the loop
between two polls; the tokens are withdrawn, the viewer drains its last frames
(bounded by VIEWER_CLOSE_TIMEOUT_S) and the session is closed (a Zenoh session left
open hangs the interpreter at exit).

The viewer's logger is started with the spawn method, which imports this module again
in the child: keep the entry point under ``if __name__ == "__main__"``.
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
import time
from dataclasses import asdict
from pathlib import Path

from pdqik.common.cli import add_version_argument
from pdqik.proto.errors import ProtocolError
from pdqik.proto.keys import DEFAULT_PREFIX, RobotKeys
from pdqik.proto.transport import (
    TransportOptions,
    add_zenoh_arguments,
    open_from_options,
    options_from_args,
)
from pdqik.server.core.errors import ServerError
from pdqik.server.core.robot import RobotModel, load_robot
from pdqik.server.runtime.errors import RobotAlreadyServedError, ServerOptionsError, ServerStartError
from pdqik.server.runtime.gc_monitor import GcMonitor
from pdqik.server.runtime.idle_latency import DEFAULT_IDLE_LATENCY_US, IdleLatencyRequest, parse_idle_latency
from pdqik.server.runtime.loop import ServerLoop
from pdqik.server.runtime.options import ServerOptions
from pdqik.server.runtime.realtime import apply_realtime
from pdqik.server.runtime.service import RobotService
from pdqik.server.runtime.single_server import ServerIdentity, check_not_served
from pdqik.server.runtime.unknown_robots import UnknownRobotWatcher
from pdqik.server.runtime.viewer_relay import attach_viewer
from pdqik.server.viewer.options import ViewerOptions, add_rerun_arguments, viewer_options_from_args
from pdqik.server.viewer.viewer import Viewer

_log = logging.getLogger("pdqik.server")

#: Bound of the viewer's close at shutdown, s. The whole stop (signal to exit) is to take
#: under a second; the logger needs a batch period (50 ms) plus the file's flush for its
#: last frames, and one that cannot finish in time is killed, with the reason in the
#: stats' ``viewer.error`` (what it had not sent is lost).
VIEWER_CLOSE_TIMEOUT_S = 0.7


def build_parser() -> argparse.ArgumentParser:
    """The command line of pdq-server."""
    p = argparse.ArgumentParser(
        prog="pdq-server", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_version_argument(p)
    p.add_argument(
        "--robot",
        action="append",
        required=True,
        type=Path,
        metavar="FILE",
        help="robot file (TOML); repeat to serve several robots in one process",
    )
    d = ServerOptions()
    p.add_argument(
        "--rate",
        type=float,
        default=d.rate_hz,
        metavar="HZ",
        help="tick rate of the loop's own work (default %(default)g)",
    )
    p.add_argument(
        "--deadline-us",
        type=float,
        default=None,
        metavar="US",
        help="budget from a target's receipt to its solution (default: one period)",
    )
    p.add_argument(
        "--stale-ms",
        type=float,
        default=d.stale_ms,
        metavar="MS",
        help="no target for this long: state STALE (default %(default)g)",
    )
    p.add_argument(
        "--status-hz",
        type=float,
        default=d.status_hz,
        metavar="HZ",
        help="ServerStatus reports per second and robot (default %(default)g)",
    )
    p.add_argument(
        "--log-every-s",
        type=float,
        default=d.log_every_s,
        metavar="S",
        help="seconds between compact log lines, 0 = none (default %(default)g)",
    )
    p.add_argument(
        "--window-s",
        type=float,
        default=d.window_s,
        metavar="S",
        help="sliding percentile window (default %(default)g)",
    )
    p.add_argument(
        "--spin-us",
        type=float,
        default=d.spin_us,
        metavar="US",
        help="busy-wait before each idle tick (default %(default)g)",
    )
    p.add_argument(
        "--busy-hold-s",
        type=float,
        default=d.busy_hold_s,
        metavar="S",
        help="busy-poll this long after a target, 0 = never (default %(default)g)",
    )
    p.add_argument(
        "--poll-sleep-us",
        type=float,
        default=d.poll_sleep_us,
        metavar="US",
        help="while busy-polling, sleep this long after an empty poll; 0 = spin (default %(default)g)",
    )
    p.add_argument(
        "--drain-budget-us",
        type=float,
        default=d.drain_budget_us,
        metavar="US",
        help="longest intake of queued targets before solving (default %(default)g)",
    )
    p.add_argument(
        "--channel-capacity",
        type=int,
        default=d.channel_capacity,
        metavar="N",
        help="targets queued per robot before Zenoh pushes back (default %(default)d)",
    )
    p.add_argument(
        "--warmup-solves",
        type=int,
        default=d.warmup_solves,
        metavar="N",
        help="solves per robot before its liveliness token (default %(default)d)",
    )
    p.add_argument("--prefix", default=DEFAULT_PREFIX, help="key prefix (default %(default)s)")
    p.add_argument(
        "--cpu",
        type=int,
        action="append",
        default=[],
        metavar="N",
        help="pin the loop thread to this CPU (repeatable; reported, not required)",
    )
    p.add_argument(
        "--fifo-priority",
        type=int,
        default=0,
        metavar="P",
        help="run the loop thread under SCHED_FIFO at priority P (reported, not "
        "required; combine with --cpu, and with --busy-hold-s 0 unless RT "
        "throttling is off: a spinning FIFO thread is stopped 50 ms each second)",
    )
    p.add_argument(
        "--idle-latency-us",
        type=_idle_latency,
        default=DEFAULT_IDLE_LATENCY_US,
        metavar="US|off",
        help="while serving, hold a PM QoS request (/dev/cpu_dma_latency) that idle "
        "CPUs wake within US us: 0 keeps them polling, the fastest wake-ups "
        "(round trip p50 ~100 instead of ~180 us on the development VM) at the "
        "price of power; 'off' leaves the idle states alone (default "
        "%(default)s; reported, not required)",
    )
    p.add_argument(
        "--stats-json",
        type=Path,
        default=None,
        metavar="PATH",
        help="write whole-run statistics here at exit",
    )
    _add_client_arguments(p, d)
    add_zenoh_arguments(p)
    add_rerun_arguments(p)
    return p


def _add_client_arguments(p: argparse.ArgumentParser, d: ServerOptions) -> None:
    """The caps on clients and queries (protocol 2)."""
    g = p.add_argument_group("clients and queries")
    g.add_argument(
        "--max-clients",
        type=int,
        default=d.max_clients,
        metavar="N",
        help="clients served at once per robot; one more is answered BUSY (default %(default)d)",
    )
    g.add_argument(
        "--client-idle-s",
        type=float,
        default=d.client_idle_s,
        metavar="S",
        help="a client silent this long is forgotten, its slot freed (default %(default)g)",
    )
    g.add_argument(
        "--queries-per-tick",
        type=int,
        default=d.queries_per_tick,
        metavar="N",
        help="info and solve queries answered per tick and robot (default %(default)d)",
    )
    g.add_argument(
        "--query-budget-us",
        type=float,
        default=d.query_budget_us,
        metavar="US",
        help="time per tick and robot for queries; the rest are answered BUSY (default %(default)g)",
    )


def _idle_latency(text: str) -> int | None:
    try:
        return parse_idle_latency(text)
    except ServerOptionsError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _options(args: argparse.Namespace) -> ServerOptions:
    return ServerOptions(
        rate_hz=args.rate,
        deadline_us=args.deadline_us,
        stale_ms=args.stale_ms,
        status_hz=args.status_hz,
        log_every_s=args.log_every_s,
        window_s=args.window_s,
        spin_us=args.spin_us,
        busy_hold_s=args.busy_hold_s,
        poll_sleep_us=args.poll_sleep_us,
        drain_budget_us=args.drain_budget_us,
        channel_capacity=args.channel_capacity,
        warmup_solves=args.warmup_solves,
        prefix=args.prefix,
        max_clients=args.max_clients,
        client_idle_s=args.client_idle_s,
        queries_per_tick=args.queries_per_tick,
        query_budget_us=args.query_budget_us,
    )


def _robots(paths: list[Path]) -> list[RobotModel]:
    robots = [load_robot(p) for p in paths]
    seen: dict[str, Path] = {}
    for path, robot in zip(paths, robots, strict=True):
        if robot.robot_id in seen:
            raise ServerStartError(
                f"robot id {robot.robot_id!r} is in both {str(seen[robot.robot_id])!r} and "
                f"{str(path)!r}; each robot needs its own id (its key prefix); pass each once"
            )
        seen[robot.robot_id] = path
    return robots


class _StopSignal:
    """Turns SIGINT/SIGTERM into loop.request_stop(), also before the loop exists."""

    def __init__(self) -> None:
        self.requested = False
        self.loop: ServerLoop | None = None

    def __call__(self, signum: int, _frame: object) -> None:
        self.requested = True
        if self.loop is not None:
            self.loop.request_stop()

    def install(self) -> None:
        signal.signal(signal.SIGTERM, self)
        signal.signal(signal.SIGINT, self)


def serve(args: argparse.Namespace, stop: _StopSignal) -> dict:
    """Runs the server until a stop signal; returns the whole-run statistics.

    Raises:
        ServerError: a setting is out of range, a robot file is bad, or the viewer did not start.
        ProtocolError: the transport cannot be opened.
    """
    options = _options(args)
    viewer_options = viewer_options_from_args(args)
    robots = _robots(args.robot)
    transport = options_from_args(args, role="server")
    with IdleLatencyRequest(args.idle_latency_us) as idle:
        _log.info("pdq-server: %s", idle.report.summary())
        stats = _serve(robots, options, viewer_options, transport, args, stop)
    stats["idle_latency"] = idle.report.as_dict()
    return stats


def _serve(
    robots: list[RobotModel],
    options: ServerOptions,
    viewer_options: ViewerOptions,
    transport: TransportOptions,
    args: argparse.Namespace,
    stop: _StopSignal,
) -> dict:
    """serve() once the settings are parsed: session, robots, viewer, loop."""
    gc_monitor = GcMonitor().install()
    try:
        with open_from_options(transport) as session:
            for robot in robots:  # before anything of ours is declared: one server per robot
                check_not_served(session, RobotKeys.for_robot(robot.robot_id, options.prefix))
            start_ns = time.monotonic_ns()
            identity = ServerIdentity.of_this_process()
            services = [
                RobotService(
                    session, robot, options, gc_monitor, index=i, start_ns=start_ns, identity=identity
                )
                for i, robot in enumerate(robots)
            ]
            unknown = UnknownRobotWatcher(session, options.prefix, tuple(r.robot_id for r in robots))
            for service in services:
                service.warm_up()
            # Before apply_realtime: the logger process must not inherit the loop thread's
            # CPU pinning or SCHED_FIFO (it would compete with the loop on its own CPU).
            viewer = Viewer.start(robots, viewer_options)
            try:
                stats = _run(services, unknown, options, gc_monitor, viewer=viewer, args=args, stop=stop)
            finally:
                viewer_stats = viewer.close(VIEWER_CLOSE_TIMEOUT_S)
            stats["viewer"] = viewer_stats
            return stats
    finally:
        gc_monitor.uninstall()


def _run(
    services: list[RobotService],
    unknown: UnknownRobotWatcher,
    options: ServerOptions,
    gc_monitor: GcMonitor,
    *,
    viewer: Viewer,
    args: argparse.Namespace,
    stop: _StopSignal,
) -> dict:
    """Freezes the heap, declares liveliness, runs the loop until stopped; returns its stats."""
    realtime = apply_realtime(tuple(args.cpu), args.fifo_priority)
    gc_monitor.freeze()
    loop = stop.loop = ServerLoop(services, options, gc_monitor, unknown_robots=unknown)
    attach_viewer(viewer, services, loop)
    for service in services:
        service.declare_alive()
        _log.info(
            "pdq-server: serving %s under %s/%s/* (deadline %.0f us, rate %g Hz)",
            service.robot.robot_id,
            options.prefix,
            service.robot.robot_id,
            options.deadline_ns / 1000.0,
            options.rate_hz,
        )
    _log.info(
        "pdq-server: loop thread %s; gc frozen (%d objects)", realtime.summary(), gc_monitor.frozen_objects
    )
    if viewer.enabled:
        _log.info(
            "pdq-server: viewer %s (logger %s), every %d frame(s): %s",
            viewer.options.mode,
            viewer.logger_priority,
            viewer.options.every,
            ", ".join(f"{k} {v}" for k, v in viewer.endpoints.items()) or "-",
        )
    try:
        if not stop.requested:
            loop.run()
    finally:
        for service in services:
            service.withdraw()
    if loop.stop_reason is not None:
        raise RobotAlreadyServedError(loop.stop_reason)
    stats = loop.stats()
    stats["realtime"] = realtime.as_dict()
    stats["options"] = asdict(options)
    return stats


def main(argv: list[str] | None = None) -> int:
    """Entry point of `pdq-server`; returns the process exit code."""
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="%(message)s")
    stop = _StopSignal()
    stop.install()
    try:
        stats = serve(args, stop)
    except (ServerError, ProtocolError) as exc:
        print(f"pdq-server: error: {exc}", file=sys.stderr)
        return 1
    if args.stats_json is not None:
        args.stats_json.write_text(json.dumps(stats, indent=2) + "\n", encoding="utf-8")
    _log.info("pdq-server: stopped after %.1f s", stats["run_s"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
