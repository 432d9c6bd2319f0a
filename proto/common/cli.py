"""Conventions every command-line program of the project follows (one helper, so they agree)."""

from __future__ import annotations

import argparse
from importlib import metadata

DISTRIBUTION = "pdqik"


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
