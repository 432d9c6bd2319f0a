"""The command line of pdq-server: its flags, their help for users, and the settings they make.

Every flag can also be set in a TOML file (``--config FILE``, pdqik.common.config_file); the
example docs/server.example.toml lists them all.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from pdqik.common.cli import add_standard_arguments
from pdqik.common.config_file import add_config_argument
from pdqik.proto.keys import DEFAULT_PREFIX
from pdqik.proto.transport import add_zenoh_arguments
from pdqik.server.runtime.errors import ServerOptionsError
from pdqik.server.runtime.idle_latency import DEFAULT_IDLE_LATENCY_US, parse_idle_latency
from pdqik.server.runtime.options import ServerOptions
from pdqik.server.runtime.ros2_options import add_ros2_arguments
from pdqik.server.runtime.workers import ANSWER, AUTO, UNKNOWN_ROBOTS, parse_worker_cpus, parse_workers
from pdqik.server.viewer.options import add_rerun_arguments

PROGRAM = "pdq-server"
#: What ``pdq-server --help`` says first.
DESCRIPTION = """\
Serves the inverse kinematics of one or more continuum robots at haptic rate (1 kHz) over Zenoh.

    pdq-server --robot robots/paper3.toml [--robot robots/uniform4.toml ...]
    pdq-server --config server.toml [flags that override the file]

A client puts a Target on <prefix>/<robot>/target and gets a Solution for it on
<prefix>/<robot>/solution, or an ErrorReply on <prefix>/<robot>/error (the contract:
proto/pdqik.proto, docs/protocol.md). The server listens on tcp/127.0.0.1:7447 unless told
otherwise (--listen), refuses to start for a robot another server already serves, and stops
on Ctrl-C or SIGTERM (writing --stats-json then). --rerun streams every answer to a Rerun
viewer or file."""


def build_parser() -> argparse.ArgumentParser:
    """The command line of pdq-server."""
    p = argparse.ArgumentParser(
        prog=PROGRAM, description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_standard_arguments(p)
    add_config_argument(p, "docs/server.example.toml")
    p.add_argument(
        "--robot",
        action="append",
        type=Path,
        metavar="FILE",
        help="robot file (TOML, see README: Robot files); repeat to serve several robots in one "
        "process (required, here or in --config)",
    )
    d = ServerOptions()
    p.add_argument(
        "--rate",
        type=float,
        default=d.rate_hz,
        metavar="HZ",
        help="how often the loop does its own work (stale check, status, queries), Hz; targets "
        "are answered as they arrive (default %(default)g)",
    )
    p.add_argument(
        "--deadline-us",
        type=float,
        default=None,
        metavar="US",
        help="the server's time budget per answer, us, from the target's receipt to its answer's "
        "send; a later answer is flagged DEADLINE_MISSED (default: one period)",
    )
    p.add_argument(
        "--max-age-ms",
        type=float,
        default=d.max_age_ms,
        metavar="MS",
        help="a streamed target older than this when its turn comes (from its client's send, "
        "beyond the link's least delay of the last 0.5 s) is answered EXPIRED and not solved, "
        "unless the target sets its own max_age_ms (default %(default)g)",
    )
    p.add_argument(
        "--stale-ms",
        type=float,
        default=d.stale_ms,
        metavar="MS",
        help="no target for this long, ms: the robot's state turns STALE (default %(default)g)",
    )
    p.add_argument(
        "--status-hz",
        type=float,
        default=d.status_hz,
        metavar="HZ",
        help="ServerStatus reports per second and robot, Hz (default %(default)g)",
    )
    p.add_argument(
        "--log-every-s",
        type=float,
        default=d.log_every_s,
        metavar="S",
        help="seconds between the one-line reports of each robot on stderr, 0 = none (default %(default)g)",
    )
    p.add_argument(
        "--window-s",
        type=float,
        default=d.window_s,
        metavar="S",
        help="length of the sliding window of the reported percentiles, s (default %(default)g)",
    )
    p.add_argument(
        "--spin-us",
        type=float,
        default=d.spin_us,
        metavar="US",
        help="busy-wait before each tick, us: low tick lateness for some CPU (default %(default)g)",
    )
    p.add_argument(
        "--busy-hold-s",
        type=float,
        default=d.busy_hold_s,
        metavar="S",
        help="after a target, poll without sleeping for this long, s: the lowest latency, one "
        "core busy; 0 = never (default %(default)g)",
    )
    p.add_argument(
        "--poll-sleep-us",
        type=float,
        default=d.poll_sleep_us,
        metavar="US",
        help="while busy-polling, sleep this long after an empty poll, us; 0 = spin (default %(default)g)",
    )
    p.add_argument(
        "--drain-budget-us",
        type=float,
        default=d.drain_budget_us,
        metavar="US",
        help="longest time spent taking queued targets in before answering, us (default %(default)g)",
    )
    p.add_argument(
        "--channel-capacity",
        type=int,
        default=d.channel_capacity,
        metavar="N",
        help="targets Zenoh may queue per robot for the loop; a burst up to this many is "
        "answered or superseded, none dropped (default %(default)d)",
    )
    p.add_argument(
        "--warmup-solves",
        type=int,
        default=d.warmup_solves,
        metavar="N",
        help="solves per robot before it is announced to clients (warms it up) (default %(default)d)",
    )
    p.add_argument(
        "--prefix",
        default=DEFAULT_PREFIX,
        help="first part of every key: <prefix>/<robot>/... (default %(default)s)",
    )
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
        help="write the whole run's statistics (JSON) to PATH at exit",
    )
    _add_client_arguments(p, d)
    _add_worker_arguments(p)
    add_zenoh_arguments(p)
    add_rerun_arguments(p)
    add_ros2_arguments(p)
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


def _add_worker_arguments(p: argparse.ArgumentParser) -> None:
    """Many robots across processes: one pdq-server per robot (or group) behind one router."""
    g = p.add_argument_group("many robots: one worker process per robot or group (README: Many robots)")
    g.add_argument(
        "--workers",
        type=parse_workers,
        default=0,
        metavar="N|auto",
        help="serve the robots from N worker processes (each a pdq-server for its robots in "
        "client mode) behind a pdq-router started on --listen, or behind the router of --mode "
        "client --connect ENDPOINT; auto = one per CPU, at most one per robot; this process "
        "supervises them, passes SIGINT/SIGTERM on, merges their --stats-json, and exits 1 "
        "naming a worker that fails (default 0: serve in this process)",
    )
    g.add_argument(
        "--unknown-robots",
        choices=UNKNOWN_ROBOTS,
        default=ANSWER,
        help="answer targets for robots that no server serves with UNKNOWN_ROBOT (answer), or "
        "not (ignore: this process then does not receive every robot's targets, which with "
        "--workers only the first worker does) (default %(default)s)",
    )
    g.add_argument(
        "--worker-cpus",
        type=parse_worker_cpus,
        default=AUTO,
        metavar="auto|off|LIST",
        help="with --workers: the CPUs the workers' loop threads are pinned to, in turn (e.g. "
        "0,1); auto = every CPU this process may use, off = none pinned (default %(default)s)",
    )


def _idle_latency(text: str) -> int | None:
    try:
        return parse_idle_latency(text)
    except ServerOptionsError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


#: ServerOptions fields that no flag sets (their defaults hold).
_NOT_FLAGS = ("busy_queries_per_tick", "query_queue")
#: The flag's dest of a ServerOptions field, where the two names differ.
_DEST_OF = {"rate_hz": "rate"}


def server_options(args: argparse.Namespace) -> ServerOptions:
    """The loop settings of parsed flags: every ServerOptions field but _NOT_FLAGS.

    Raises:
        ServerOptionsError: a value is out of range.
    """
    names = [f.name for f in dataclasses.fields(ServerOptions) if f.name not in _NOT_FLAGS]
    return ServerOptions(**{name: getattr(args, _DEST_OF.get(name, name)) for name in names})
