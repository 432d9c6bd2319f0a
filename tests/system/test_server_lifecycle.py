"""pdq-server as a real process on loopback: deadline misses, a clean stop on SIGTERM that
withdraws its liveliness, starts that fail, usage errors and the config file."""

from __future__ import annotations

import json
import re
import signal
import socket
import subprocess
import sys
import time

import pytest
import zenoh

from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus

from loopback import drain, endpoint, free_port, wait_for
from server_process import REPO, STARTUP_S
from server_session import FIFO, PATIENCE_S, Robot, Server

pytestmark = pytest.mark.system

#: How long the error of a server that refuses to start may take, s (imports on a loaded machine).
FAILING_START_S = 180.0


def test_a_tiny_budget_flags_every_answer_missed_and_sigterm_stops_the_server_cleanly(tmp_path):
    # 1 us: no machine answers in time; a 10 s maximum age: no machine's stall expires a target
    srv = Server(
        tmp_path, ["paper3.toml"], "--deadline-us", "1", "--max-age-ms", "10000", "--status-hz", "50"
    )
    try:
        srv.wait_alive(1)
        robot = Robot(srv, "paper3")
        for seq in range(1, 6):
            robot.send(seq, Pose((19.8, 0.0, 148.5)))
            sol = robot.solution()
            assert sol.status == WireStatus.DEADLINE_MISSED and "deadline from receipt" in sol.message
        status = wait_for(lambda: (s := robot.latest_status()).missed >= 5 and s, PATIENCE_S)
        assert status and status.missed_gc + status.missed_solver + status.missed_scheduling == 5
        assert status.expired == 0
        drain(srv.alive)
        t0 = time.monotonic()
        srv.proc.send_signal(signal.SIGTERM)
        srv.proc.wait(timeout=PATIENCE_S)  # by itself (a quiet machine: well under a second)
        print(f"SIGTERM to exit: {time.monotonic() - t0:.3f} s")
        assert srv.proc.returncode == 0, srv.log()
        gone = wait_for(srv.alive.try_recv, PATIENCE_S)
        assert gone is not None and gone.kind == zenoh.SampleKind.DELETE
        stats = json.loads(srv.stats_path.read_text())
        assert stats["robots"]["paper3"]["counters"]["missed"] == 5
    finally:
        srv.close()


def _run_server(*args: str, timeout_s: float = FAILING_START_S) -> subprocess.CompletedProcess:
    return subprocess.run(  # noqa: PLW1510 - the exit code is what the tests read
        [sys.executable, "-m", "pdqik.server.runtime.app", *args],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=timeout_s,
    )


@pytest.mark.parametrize(
    "args, message",
    [
        (["--robot", "robots/paper3.toml", "--robot", "robots/paper3.toml"], "robot id 'paper3' is in both"),
        (["--robot", "robots/missing.toml"], "cannot read robot file"),
        (
            ["--robot", "robots/paper3.toml", "--rerun", "save", "pyproject.toml/run.rrd"],
            "viewer logger (mode 'save') did not start",
        ),
    ],
)
def test_a_start_that_fails_exits_with_code_1_and_says_why_in_a_timestamped_log_line(args, message):
    done = _run_server("--listen", endpoint(free_port()), *args)
    assert done.returncode == 1 and message in done.stderr, done.stderr
    line = next(line for line in done.stderr.splitlines() if message in line)
    assert re.match(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3} pdq-server ERROR ", line), line


@pytest.mark.parametrize(
    "args, message",
    [
        (["--robot", "robots/paper3.toml", "--rate", "0"], "rate_hz = 0.0; allowed"),
        (["--robot", "robots/paper3.toml", "--rerun", "save", "run.txt"], "needs a file ending in .rrd"),
        (["--robot", "robots/paper3.toml", "--listen", "127.0.0.1:7447"], "is not a Zenoh locator"),
        (["--robot", "robots/paper3.toml", "--bogus"], "unrecognized arguments: --bogus"),
        ([], "no robot to serve"),
    ],
    ids=["range", "viewer", "endpoint", "flag", "no-robot"],
)
def test_a_usage_error_exits_with_code_2_and_the_usage(args, message):
    done = _run_server(*args)
    assert done.returncode == 2 and message in done.stderr, done.stderr
    assert done.stderr.startswith("usage: pdq-server")


def _log_time_s(line: str) -> float:
    """The time of day of a log line's stamp (2026-01-31T12:00:00.123 ...), s."""
    stamp = line.split(" ", 1)[0].split("T")[1]
    h, m, sec = stamp.split(":")
    return 3600 * int(h) + 60 * int(m) + float(sec)


def test_a_listen_endpoint_in_use_is_a_named_error_at_once(tmp_path):
    port = free_port()
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", port))
        taken.listen()
        done = _run_server("--listen", endpoint(port), "--robot", "robots/paper3.toml")
    assert done.returncode == 1, done.stderr
    assert f"cannot listen on tcp/127.0.0.1:{port}: the address is in use" in done.stderr
    assert "start the server first" not in done.stderr
    # From the server's first log line (its imports done) to the error, by the log's own stamps:
    # the session fails at once, not after the 10 s of retries meant for a missing server (a
    # quiet machine takes ~20 ms; 5 s leaves room for a loaded one's stalls, far from 10 s).
    lines = done.stderr.splitlines()
    error = next(line for line in lines if "cannot listen on" in line)
    assert _log_time_s(error) - _log_time_s(lines[0]) < 5.0, done.stderr


def test_a_config_file_sets_the_flags_and_the_command_line_overrides_it(tmp_path):
    config = tmp_path / "server.toml"
    config.write_text(
        'robot = ["robots/paper3.toml"]\nprefix = "from-file"\nstatus_hz = 20\nlog_every_s = 0\n',
        encoding="utf-8",
    )
    srv = Server(tmp_path, [], "--config", str(config), "--prefix", "lab")
    try:
        sub = srv.client.liveliness().declare_subscriber("lab/*/alive", FIFO(8), history=True)
        sample = wait_for(sub.try_recv, STARTUP_S)
        assert sample is not None and str(sample.key_expr) == "lab/paper3/alive", srv.log()
    finally:
        srv.close()


def test_an_unknown_key_in_the_config_file_is_a_usage_error_naming_it(tmp_path):
    config = tmp_path / "server.toml"
    config.write_text('robot = ["robots/paper3.toml"]\ndeadline = 1000\n', encoding="utf-8")
    done = _run_server("--config", str(config))
    assert done.returncode == 2, done.stderr
    assert "unknown key 'deadline'" in done.stderr and "did you mean 'deadline_us'?" in done.stderr
