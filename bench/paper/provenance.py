"""Where and from what a run of the evaluation came: machine, CPU, git commit, versions, load."""

from __future__ import annotations

import datetime
import math
import os
import platform
import subprocess
from pathlib import Path

import numpy as np

_REPO = Path(__file__).resolve().parents[2]  # the checkout when installed in editable mode


def _git(*args: str) -> str:
    try:
        done = subprocess.run(
            ["git", "-C", str(_REPO), *args], check=False, capture_output=True, text=True, timeout=10
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return done.stdout.strip() or "unknown"


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo, or what ``platform`` knows."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            for line in handle:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def load_average() -> float:
    """The 1-minute load average, or NaN where the system has none."""
    try:
        return os.getloadavg()[0]
    except OSError:
        return math.nan


def machine_info(load_at_start: float) -> dict:
    """Platform, CPU, Python and numpy, git revision and commit, date and load of this run.

    Args:
        load_at_start: The 1-minute load average when the run began.
    """
    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "processor": cpu_model(),
        "cpus": os.cpu_count(),
        "git": _git("describe", "--always", "--dirty"),
        "git_commit": _git("rev-parse", "HEAD"),
        "numpy": np.__version__,
        "date_utc": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "load_average_start": load_at_start,
        "load_average_end": load_average(),
    }
