"""`pdq-bench loop` as a child process, for the benchmark's end-to-end tests."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path


def run_bench_loop(*flags: str, timeout_s: float) -> subprocess.CompletedProcess:
    """Runs ``pdq-bench loop FLAGS`` (through this interpreter), output captured as text."""
    return subprocess.run(
        [sys.executable, "-m", "pdqik.bench.cli", "loop", *flags],
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=False,
    )


def bench_loop_json(
    json_path: Path, *flags: str, timeout_s: float
) -> tuple[subprocess.CompletedProcess, dict]:
    """Runs ``pdq-bench loop FLAGS --json json_path``, asserts it succeeded, returns the run
    and the JSON it wrote."""
    done = run_bench_loop(*flags, "--json", str(json_path), timeout_s=timeout_s)
    assert done.returncode == 0, done.stdout + done.stderr
    return done, json.loads(json_path.read_text())
