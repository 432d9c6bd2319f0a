"""Child processes: stopped with a signal, or killed outright, always reaped."""

from __future__ import annotations

import os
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


def test_a_child_tied_to_its_parent_gets_sigterm_when_the_parent_is_killed(tmp_path):
    from pdqik.common.processes import die_with_parent

    assert die_with_parent() is None  # in this process: harmless
    pid_file = tmp_path / "grandchild.pid"
    parent = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import subprocess, sys, time\n"
            "from pdqik.common.processes import die_with_parent\n"
            "child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'], "
            "preexec_fn=die_with_parent)\n"
            f"open({str(pid_file)!r}, 'w').write(str(child.pid))\n"
            "time.sleep(60)\n",
        ]
    )
    try:
        for _ in range(500):  # bounded: at most 10 s
            if pid_file.exists() and pid_file.read_text():
                break
            time.sleep(0.02)
        grandchild = int(pid_file.read_text())
        kill_child(parent)
        for _ in range(500):
            try:
                os.kill(grandchild, 0)
            except ProcessLookupError:
                break
            # it is the parent's child: once it ends it is reaped by init, not by us
            if _state(grandchild) == "Z":
                break
            time.sleep(0.02)
        else:
            os.kill(grandchild, signal.SIGKILL)
            raise AssertionError("the grandchild outlived its parent by 10 s")
    finally:
        kill_child(parent)


def _state(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/stat") as f:
            stat = f.read()
    except OSError:
        return "gone"
    return stat[stat.rindex(")") + 2]
