"""Child processes: stopped with a signal, or killed outright, always reaped."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

from pdqik.common.processes import kill_child, stop_child


def _sleeper() -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])


def test_a_killed_child_is_reaped_and_the_kill_time_is_returned():
    proc = _sleeper()
    before = time.monotonic_ns()
    killed = kill_child(proc)
    assert before <= killed <= time.monotonic_ns()
    assert proc.returncode == -signal.SIGKILL


def test_a_stopped_child_gets_sigterm_and_one_that_already_exited_is_only_reaped():
    proc = _sleeper()
    assert stop_child(proc, 10.0) == -signal.SIGTERM
    assert stop_child(proc, 10.0) == -signal.SIGTERM
