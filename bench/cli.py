"""`pdq-bench`: the project's benchmarks, one sub-command each.

Each sub-command lives in its own module (MODULES) with ``add_arguments(parser)`` and
``run(args) -> int``; only the chosen one is imported, so that ``--help`` stays fast. A
sub-command raises BenchOptionsError for flags that do not go together or a value out of range:
that is a usage error, answered with the sub-command's own usage (as is an unknown flag after it).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

from pdqik.bench.errors import BenchOptionsError
from pdqik.common.cli import (
    EXIT_FAILURE,
    add_log_level_argument,
    add_standard_arguments,
    configure_logging,
)
from pdqik.common.extras import MissingExtraError, require_extra
from pdqik.proto.zenoh_logging import init_zenoh_logging

PROGRAM = "pdq-bench"
_log = logging.getLogger("pdqik.bench")
DESCRIPTION = """\
The project's benchmarks, one sub-command each; `pdq-bench COMMAND --help` explains its flags.

    pdq-bench solver [--sections N ...] [--json PATH]   per-solve timing, PDQ and its baselines
    pdq-bench paper [--quick] [--out DIR]               the paper's evaluation (Tables I-IV, Fig. 3-4)
    pdq-bench loop [--seconds S] [--rate HZ] [--json PATH]   the 1 kHz server loop over Zenoh
    pdq-bench robustness [--json PATH]                  far jumps, phi-free departures, unreachable
    pdq-bench attack --kind stop|payload|strings|queries|two-clients|stuck-peer [--via-router]
                     [--json PATH]                      faults and hostile input against a 1 kHz client
    pdq-bench link --delay-ms D [--jitter-ms J] [--seconds S] [--json PATH]   pdq-haptic over a
                                                        delaying link: EXPIRED, stale, tracking
    pdq-bench fuzz [--payloads N] [--keys N] [--seed S] [--json PATH]   seeded fuzz of Targets
    pdq-bench reconnect [--outage-s S] [--json PATH]    router, server, client killed and restarted
    pdq-bench soak --minutes N [--json PATH]            1 kHz for minutes: losses, misses, growth
    pdq-bench ros2 [--seconds S] [--face dds|zenoh|both] [--json PATH]   PoseStamped in to
                                                        JointState out through the ROS 2 faces
    pdq-bench teleop --delay-ms D [D ...] [--passivity on|off|both] [--json PATH]   a simulated
                                                        hand through a delayed link: energy, forces,
                                                        the wall, clutch, tracking

Timing figures need a quiet machine: any other busy process moves the tails by milliseconds."""

COMMANDS = {
    "solver": "per-solve timing along the paper's circle: PDQ, the paper's IJ, DLS and SQP on HTM, same run",
    "paper": "the paper's evaluation: paths, metrics, Tables I-IV, Fig. 3 and Fig. 4",
    "loop": "server loop benchmark: tick lateness, receive-to-publish, round trip, accounting",
    "robustness": "far jumps, phi-free departures, unreachable episodes: success, truth, continuity",
    "attack": "a fault or hostile input against a real server while a 1 kHz client runs",
    "fuzz": "seeded byte-level fuzz of Target payloads and keys under the robot's prefix",
    "reconnect": "router, server and a client killed and restarted through a router: time to a fresh answer",
    "soak": "server and client processes at 1 kHz for minutes: accounting, misses, RSS, fds, threads",
    "ros2": "PoseStamped in to JointState out at 1 kHz through the rmw_zenoh and DDS faces: p50/p99, lost",
    "link": "pdq-haptic through a link with delay and jitter: round trip, EXPIRED, stale, tracking error",
    "teleop": "a simulated hand through a delayed link, passivity on and off: energy, force, wall, clutch",
}


#: The module of each sub-command (with ``add_arguments(parser)`` and ``run(args) -> int``).
MODULES = {
    "solver": "pdqik.bench.solver",
    "paper": "pdqik.bench.paper.command",
    "loop": "pdqik.bench.loop",
    "robustness": "pdqik.bench.robustness",
    "attack": "pdqik.bench.attack",
    "fuzz": "pdqik.bench.fuzz",
    "reconnect": "pdqik.bench.reconnect",
    "soak": "pdqik.bench.soak",
    "ros2": "pdqik.bench.ros2",
    "link": "pdqik.bench.link",
    "teleop": "pdqik.bench.teleop",
}


def _module(name: str):
    return importlib.import_module(MODULES[name])


def build_parsers(argv: Sequence[str]) -> tuple[argparse.ArgumentParser, dict[str, argparse.ArgumentParser]]:
    """The parser and each sub-command's; only the chosen sub-command's module is imported."""
    parser = argparse.ArgumentParser(
        prog=PROGRAM, description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_standard_arguments(parser)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    chosen = next((a for a in argv if a in COMMANDS), None)
    subparsers = {}
    for name, text in COMMANDS.items():
        p = subparsers[name] = sub.add_parser(
            name,
            help=text,
            description=text,
            epilog=parser.epilog,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        add_log_level_argument(p, inherited=True)
        if name == chosen:
            try:
                _module(name).add_arguments(p)
            except ModuleNotFoundError as exc:
                if exc.name != MODULES[name]:
                    raise
                parser.error(f"benchmark {name!r} is not available in this build")
    return parser, subparsers


def build_parser(argv: Sequence[str]) -> argparse.ArgumentParser:
    """The top-level parser of build_parsers."""
    return build_parsers(argv)[0]


def main(argv: list[str] | None = None) -> int:
    """Entry point of `pdq-bench`; returns the process exit code (pdqik.common.cli)."""
    args_list = sys.argv[1:] if argv is None else argv
    parser, subparsers = build_parsers(args_list)
    args, unknown = parser.parse_known_args(args_list)
    sub = subparsers[args.command]
    if unknown:  # argparse would blame the top level for what follows the sub-command
        after = args_list.index(unknown[0]) > args_list.index(args.command)
        (sub if after else parser).error(f"unrecognized arguments: {' '.join(unknown)}")
    configure_logging(args.log_level, f"{PROGRAM} {args.command}")
    init_zenoh_logging()
    try:
        require_extra(PROGRAM, "server", "casadi")  # every benchmark runs the solver or a server
    except MissingExtraError as exc:
        _log.error("%s", exc)
        return EXIT_FAILURE
    try:
        return int(_module(args.command).run(args))
    except BenchOptionsError as exc:
        sub.error(str(exc))  # exits with the sub-command's usage and EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
