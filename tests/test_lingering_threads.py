"""The suite's own guard (tests/conftest.py): a test that fails before it closes a Zenoh session
leaves a thread that would keep Python from exiting; the run names it and ends, failed."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

LEAKING_TEST = """
from loopback import free_port, listening_session


def test_fails_with_a_callback_session_open():
    session = listening_session(free_port())
    session.declare_subscriber("pdqik-test/leak/**", lambda sample: None)
    assert {passes}
"""


def _run(tmp_path: Path, passes: bool) -> subprocess.CompletedProcess:
    test = tmp_path / "test_leak.py"
    test.write_text(LEAKING_TEST.format(passes=passes))
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(REPO / "tests"), str(REPO / "tests" / "support")]),
    }
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "conftest", str(test)]
    return subprocess.run(
        cmd, capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path, check=False
    )


def test_a_run_whose_failed_test_left_a_zenoh_callback_thread_ends_failed_and_names_it(tmp_path):
    done = _run(tmp_path, passes=False)  # without the guard it would never end (timeout: 120 s)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "tests left 1 thread(s) running after the run: " in done.stderr and "pyo3-closure" in done.stderr


def test_a_run_that_leaves_no_thread_ends_as_its_tests_did(tmp_path):
    done = _run(tmp_path, passes=True)  # the passed test's session is dropped with its frame
    assert done.returncode == 0, done.stdout + done.stderr
    assert "tests left" not in done.stderr
