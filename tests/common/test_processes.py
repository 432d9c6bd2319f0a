"""Child processes: stopped with a signal, or killed outright, always reaped."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time

from pdqik.common import processes
from pdqik.common.processes import kill_child, stop_child, wait_while_running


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


def test_waiting_on_a_running_child_returns_what_the_probe_found_in_its_output(tmp_path):
    log = tmp_path / "child.log"
    with open(log, "wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-c", "print('ready 42', flush=True); import time; time.sleep(60)"], stdout=out
        )
    try:
        found = wait_while_running(proc, lambda: "ready 42" in log.read_text(), 30.0, 0.01)
    finally:
        kill_child(proc)
    assert found is True


def test_waiting_on_a_child_that_exits_without_the_line_gives_up_at_its_exit_not_the_timeout(tmp_path):
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    begin = time.monotonic()
    assert wait_while_running(proc, lambda: False, 60.0, 0.01) is None
    assert time.monotonic() - begin < 50.0  # well before the timeout: it saw the exit
    kill_child(proc)


def test_waiting_on_a_child_that_runs_on_gives_up_after_the_timeout():
    proc = _sleeper()
    try:
        assert wait_while_running(proc, lambda: None, 0.2, 0.01) is None
        assert proc.poll() is None
    finally:
        kill_child(proc)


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


def test_a_free_port_lies_outside_the_kernels_ephemeral_range_and_can_be_listened_on():
    first, last = processes._port_range()
    ephemeral = processes.EPHEMERAL_RANGE_FILE.read_text().split()
    low, high = int(ephemeral[0]), int(ephemeral[1])
    assert last < low or first > high  # no connecting socket takes its local port from there
    ports = {processes.free_loopback_port() for _ in range(20)}
    assert all(first <= p <= last for p in ports) and len(ports) > 1  # drawn at random
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", ports.pop()))
        sock.listen()


def test_with_no_room_beside_the_ephemeral_range_the_kernel_picks_the_port(tmp_path, monkeypatch):
    whole = tmp_path / "ip_local_port_range"
    whole.write_text("1024\t65535\n")
    monkeypatch.setattr(processes, "EPHEMERAL_RANGE_FILE", whole)
    assert processes._port_range()[0] > processes._port_range()[1]
    assert 1024 <= processes.free_loopback_port() <= 65535
