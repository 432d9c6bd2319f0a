"""Conventions every command-line program of the project follows (one helper, so they agree).

Every program answers ``--version`` and ``--log-level``, writes its log lines to stderr with a
time stamp, its level and its name, ends with one of the exit codes below, and says so in the
last lines of its ``--help`` (EPILOG). Results go to stdout (or a file), log lines to stderr.
"""

from __future__ import annotations

import argparse
import logging
import sys
from importlib import metadata

from pdqik.common.log_writer import DroppingQueueHandler

DISTRIBUTION = "pdqik"
#: The program did what it was asked.
EXIT_OK = 0
#: It ran and failed: a file it reads is bad, Zenoh or the server failed, a check did not pass.
EXIT_FAILURE = 1
#: The command line (or a file holding flags, pdq-server --config) asks for something that is not
#: allowed: an unknown flag or key, a value of the wrong type or outside its range.
EXIT_USAGE = 2
LOG_LEVELS = ("debug", "info", "warning", "error")
DEFAULT_LOG_LEVEL = "info"
#: Time stamps of log lines: local time to the millisecond, ISO 8601.
_DATE_FORMAT = "%Y-%m-%dT%H:%M:%S"
#: The last lines of every program's --help.
EPILOG = (
    "exit status: 0 done; 1 runtime failure (a bad robot file, no server found, a port in use,\n"
    "  a failed check); 2 usage error (an unknown flag or key, a value out of range)\n"
    "environment: RUST_LOG sets the level of Zenoh's own log lines, which Zenoh writes to\n"
    "  stdout (e.g. RUST_LOG=debug; default: errors only)"
)


def version() -> str:
    """The installed distribution's version ("unknown" when run from a source tree)."""
    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        return "unknown"


def add_version_argument(parser: argparse.ArgumentParser) -> None:
    """Adds ``--version``: prints ``<prog> <version>`` and exits 0."""
    parser.add_argument(
        "--version",
        action="version",
        version=f"%(prog)s {version()}",
        help="print the program's version and exit",
    )


def add_log_level_argument(parser: argparse.ArgumentParser, *, inherited: bool = False) -> None:
    """Adds ``--log-level debug|info|warning|error``.

    Args:
        parser: The program's parser, or one of its sub-command parsers.
        inherited: For a sub-command's parser: the flag sets the level only when given there, so
            that ``prog --log-level debug sub`` and ``prog sub --log-level debug`` both work.
    """
    parser.add_argument(
        "--log-level",
        choices=LOG_LEVELS,
        default=argparse.SUPPRESS if inherited else DEFAULT_LOG_LEVEL,
        help=f"least severe log lines to write to stderr (default: {DEFAULT_LOG_LEVEL})",
    )


def add_standard_arguments(parser: argparse.ArgumentParser) -> None:
    """``--version`` and ``--log-level``, and the exit codes at the end of ``--help``."""
    add_version_argument(parser)
    add_log_level_argument(parser)
    parser.epilog = f"{parser.epilog}\n\n{EPILOG}" if parser.epilog else EPILOG


def configure_logging(level: str, program: str, *, nonblocking: bool = False) -> DroppingQueueHandler | None:
    """Sends log lines of ``level`` and above to stderr as
    ``2026-01-31T12:00:00.123 pdq-server INFO serving paper3 ...``.

    Args:
        level: One of LOG_LEVELS.
        program: The program's name, written into every line.
        nonblocking: Write the lines from a thread of their own, dropping (and counting) those
            that find its queue full, so that logging never waits on a stderr nobody reads
            (log_writer.py; pdq-server's loop thread logs).

    Returns:
        The non-blocking handler (its ``stats()`` count what was dropped), or None.
    """
    line_format = f"%(asctime)s.%(msecs)03d {program} %(levelname)s %(message)s"
    if not nonblocking:
        logging.basicConfig(
            level=level.upper(), stream=sys.stderr, format=line_format, datefmt=_DATE_FORMAT, force=True
        )
        return None
    handler = DroppingQueueHandler(sys.stderr)
    handler.setFormatter(logging.Formatter(line_format, _DATE_FORMAT))
    logging.basicConfig(level=level.upper(), handlers=[handler], force=True)
    return handler
