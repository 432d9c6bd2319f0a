"""`pdq-bench`: the project's benchmarks, one sub-command each.

    pdq-bench solver [--sections N ...] [--json PATH]   per-solve timing, PDQ and IJ side by side
    pdq-bench paper [--quick] [--out DIR]               the paper's evaluation (Tables I-IV, Fig. 3-4)
    pdq-bench loop [--seconds S] [--rate HZ] [--json PATH]   the 1 kHz server loop over Zenoh
    pdq-bench attack --kind stop|payload|strings|queries|two-clients [--json PATH]   faults and
                                                        hostile input against a 1 kHz client
    pdq-bench fuzz [--seconds S] [--seed N] [--json PATH]   seeded fuzz of Target payloads and keys
    pdq-bench reconnect [--outage-s S] [--json PATH]    router, server, client killed and restarted
    pdq-bench soak --minutes N [--json PATH]            hours of 1 kHz in minutes: losses, misses, growth

Each sub-command lives in its own module (MODULES) with
`add_arguments(parser)` and `run(args) -> int`; modules are imported only when chosen.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from pdqik.common.cli import add_version_argument

COMMANDS = {
    "solver": "per-solve timing along the paper's circle, PDQ and IJ in the same run",
    "paper": "the paper's evaluation: paths, metrics, Tables I-IV, Fig. 3 and Fig. 4",
    "loop": "server loop benchmark: tick lateness, receive-to-publish, round trip, accounting",
    "robustness": "far jumps, phi-free departures, unreachable episodes: success, truth, continuity",
    "attack": "a fault or hostile input against a real server while a 1 kHz client runs",
    "fuzz": "seeded byte-level fuzz of Target payloads and keys under the robot's prefix",
    "reconnect": "router, server and a client killed and restarted through a router: time to a fresh answer",
    "soak": "server and client processes at 1 kHz for minutes: accounting, misses, RSS, fds, threads",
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
}


def _module(name: str):
    return importlib.import_module(MODULES[name])


def build_parser(argv: list[str]) -> argparse.ArgumentParser:
    """The parser; only the chosen sub-command's module is imported (to keep --help fast)."""
    parser = argparse.ArgumentParser(
        prog="pdq-bench", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_version_argument(parser)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    chosen = next((a for a in argv if a in COMMANDS), None)
    for name, text in COMMANDS.items():
        p = sub.add_parser(name, help=text, description=text)
        if name == chosen:
            try:
                _module(name).add_arguments(p)
            except ModuleNotFoundError as exc:
                if exc.name != MODULES[name]:
                    raise
                parser.error(f"benchmark {name!r} is not available in this build")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of `pdq-bench`."""
    args_list = sys.argv[1:] if argv is None else argv
    args = build_parser(args_list).parse_args(args_list)
    return int(_module(args.command).run(args))


if __name__ == "__main__":
    sys.exit(main())
