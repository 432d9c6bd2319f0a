"""`pdq-server --workers N|auto`: the plan of a deployment of one pdq-server per robot (or group).

The parent process serves nothing itself. It starts a pdq-router on its --listen endpoint (or
uses the router of ``--mode client --connect ENDPOINT``), then one worker per group of robots:
a normal pdq-server for those robots in client mode through that router, its loop thread pinned
to a CPU of its own (``--worker-cpus``), every other flag of the parent passed on unchanged
(each worker's command line is logged: the same command starts that worker by hand, on this
machine or another one that reaches the router). supervisor.py runs the plan.

This module holds what is decided before anything starts: the flags' values and the checks of
the flags that do not go together with --workers (usage errors that name the flag), the groups
of robots, the CPUs, and each worker's command line (only the first worker answers targets
for robots served nowhere), rebuilt from the parsed flags (so that a
--config file's settings reach the workers as the command line's do).
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from pdqik.common.config_file import settable
from pdqik.proto.transport import DEFAULT_ENDPOINT
from pdqik.server.runtime.errors import ServerOptionsError

AUTO = "auto"
OFF = "off"
#: --unknown-robots: answer targets for robots served nowhere, or not.
ANSWER, IGNORE = "answer", "ignore"
UNKNOWN_ROBOTS = (ANSWER, IGNORE)
#: The largest number of workers one parent starts.
MAX_WORKERS = 256
#: Flags a worker gets from its plan, not from the parent's command line.
WORKER_OWN = frozenset(
    {
        "robot",
        "workers",
        "worker_cpus",
        "mode",
        "connect",
        "listen",
        "stats_json",
        "cpu",
        "config",
        "unknown_robots",
    }
)
#: The text of a flag's None value, where it has one (``--idle-latency-us off``).
_NONE_TEXT = {"idle_latency_us": "off"}


def parse_workers(text: str) -> int | str:
    """``--workers``: 0 (serve in this process), a count 1..MAX_WORKERS, or "auto"."""
    if text == AUTO:
        return AUTO
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a count or 'auto'; pass e.g. 4 or auto") from None
    if not 0 <= value <= MAX_WORKERS:
        raise argparse.ArgumentTypeError(f"{value} is outside 0..{MAX_WORKERS} (0: no workers)")
    return value


def parse_worker_cpus(text: str) -> tuple[int, ...] | str:
    """``--worker-cpus``: "auto", "off" or a comma-separated list of CPU numbers."""
    if text in (AUTO, OFF):
        return text
    try:
        cpus = tuple(int(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not 'auto', 'off' or a list of CPU numbers such as 0,1"
        ) from None
    if not cpus or min(cpus) < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: CPU numbers are >= 0, e.g. 0,1")
    return cpus


def usable_cpus() -> tuple[int, ...]:
    """The CPUs this process may run on."""
    try:
        return tuple(sorted(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return tuple(range(os.cpu_count() or 1))


def check_worker_flags(args: argparse.Namespace) -> None:
    """Raises ServerOptionsError, naming the flag, for flags that do not go with --workers."""
    if not args.workers:
        if args.worker_cpus != AUTO:
            raise ServerOptionsError(f"--worker-cpus {_text(args.worker_cpus)} belongs to --workers; add it")
        return
    count = len(args.robot or ())
    if isinstance(args.workers, int) and args.workers > count:
        raise ServerOptionsError(
            f"--workers {args.workers} for {count} robot(s): at most one worker per robot; pass "
            f"--workers {count} or auto"
        )
    if args.rerun[0] != "off":
        raise ServerOptionsError(
            "--rerun with --workers: each worker would write the same file or bind the same ports; "
            "leave --rerun off, or serve these robots from one process"
        )
    if args.cpu:
        raise ServerOptionsError("--cpu pins one loop thread; with --workers pass --worker-cpus instead")
    if args.mode not in (None, "client"):
        raise ServerOptionsError(
            f"--mode {args.mode} with --workers: the workers reach a router in client mode; leave "
            "--mode out (a router is started on --listen) or pass --mode client --connect ENDPOINT"
        )
    if args.mode == "client" and args.listen:
        raise ServerOptionsError(
            "--listen with --mode client --workers: the router of --connect listens, not this process"
        )
    if args.mode is None and args.connect:
        raise ServerOptionsError("--connect with --workers needs --mode client (a router of yours)")
    if args.mode is None and len(args.listen) > 1:
        raise ServerOptionsError("--workers starts one router on one --listen endpoint; pass one")
    if args.mode is None and args.zenoh_config is not None:
        raise ServerOptionsError(
            "--zenoh-config with --workers: start a router with that configuration yourself and "
            "pass --mode client --connect ENDPOINT"
        )


def _text(value: object) -> str:
    return ",".join(map(str, value)) if isinstance(value, tuple) else str(value)


@dataclass(frozen=True, slots=True)
class WorkerPlan:
    """One worker: its robots and the CPU of its loop thread.

    Attributes:
        index: 0.. in start order.
        robot_files: The robot files it serves.
        robot_ids: Their ids.
        cpu: The CPU its loop thread is pinned to (None: not pinned).
    """

    index: int
    robot_files: tuple[Path, ...]
    robot_ids: tuple[str, ...]
    cpu: int | None

    @property
    def name(self) -> str:
        """How logs and errors name it: "worker 2 (lt2, lt3)"."""
        return f"worker {self.index} ({', '.join(self.robot_ids)})"


def plan_workers(
    robot_files: list[Path], robot_ids: list[str], workers: int | str, worker_cpus: tuple[int, ...] | str
) -> list[WorkerPlan]:
    """The workers: robots in order, in groups as even as can be (the first ones one larger).

    Args:
        robot_files: Every robot file, in order.
        robot_ids: Their ids.
        workers: A count, or "auto": one per usable CPU, at most one per robot.
        worker_cpus: "auto" (the usable CPUs in turn), "off", or the CPUs to use in turn.
    """
    cpus = usable_cpus()
    count = min(len(robot_files), len(cpus) if workers == AUTO else int(workers))
    pins: tuple[int, ...] = (
        cpus if worker_cpus == AUTO else () if isinstance(worker_cpus, str) else worker_cpus
    )
    size, extra = divmod(len(robot_files), count)
    plans, at = [], 0
    for k in range(count):
        n = size + (1 if k < extra else 0)
        cpu = pins[k % len(pins)] if pins else None
        plans.append(WorkerPlan(k, tuple(robot_files[at : at + n]), tuple(robot_ids[at : at + n]), cpu))
        at += n
    return plans


def router_endpoint(args: argparse.Namespace) -> tuple[str, bool]:
    """(The endpoint the workers connect to, whether the parent starts a router there)."""
    if args.mode == "client":
        return (args.connect[0] if args.connect else DEFAULT_ENDPOINT), False
    listen = args.listen[0] if args.listen else DEFAULT_ENDPOINT
    return listen, True


def connect_endpoint(listen: str) -> str:
    """Where a local process reaches a router listening on ``listen`` (any address: loopback)."""
    for anywhere, loopback in (("/0.0.0.0:", "/127.0.0.1:"), ("/[::]:", "/[::1]:")):
        listen = listen.replace(anywhere, loopback)
    return listen


def worker_command(
    parser: argparse.ArgumentParser, args: argparse.Namespace, plan: WorkerPlan, router: str, stats: Path
) -> list[str]:
    """The command line of one worker: this interpreter's pdq-server with the parent's flags.

    Raises:
        ServerOptionsError: a flag's value cannot be written back as text (none so far).
    """
    words = [sys.executable, "-m", "pdqik.server.runtime.app"]
    for dest, action in settable(parser).items():
        if dest not in WORKER_OWN:
            words += flag_words(action, getattr(args, dest))
    for path in plan.robot_files:
        words.append(f"--robot={path}")
    words += ["--mode", "client", f"--connect={router}", f"--stats-json={stats}"]
    # Every target of every robot reaches a process that answers unknown robots (a wildcard
    # subscriber): one such worker is enough, N of them would take N times the traffic.
    answers = args.unknown_robots == ANSWER and plan.index == 0
    words.append(f"--unknown-robots={ANSWER if answers else IGNORE}")
    if plan.cpu is not None:
        words.append(f"--cpu={plan.cpu}")
    return words


def flag_words(action: argparse.Action, value: object) -> list[str]:
    """The command-line words that give ``action`` the parsed ``value`` ([] for its default).

    Raises:
        ServerOptionsError: a None value where the flag has no text for None.
    """
    if value == action.default:
        return []
    flag = next(o for o in action.option_strings if o.startswith("--"))
    if action.nargs == 0:
        return [flag] if value == action.const else []
    if isinstance(action, argparse._AppendAction):  # argparse has no public name for it
        return [f"{flag}={item}" for item in value]  # type: ignore[attr-defined]
    if action.nargs in ("+", "*"):
        return [flag, *map(str, value)]  # type: ignore[call-overload]
    if value is None:
        if action.dest not in _NONE_TEXT:
            raise ServerOptionsError(f"{flag}: its value cannot be passed on to a worker")
        return [f"{flag}={_NONE_TEXT[action.dest]}"]
    return [f"{flag}={_text(value)}"]  # "=": a value may start with "-"
