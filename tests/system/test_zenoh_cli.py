"""zenoh-cli with pdqik's codec plugin (the [tools] extra) against a real pdq-server: a Solution, the
RobotInfo and the stream shown as JSON, a solve sent as JSON."""

from __future__ import annotations

import contextlib
import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from pdqik.proto.transport import PROJECT_CONFIG_FILES

from server_process import ServerProcess

pytestmark = pytest.mark.system

ZENOH = str(Path(sys.executable).with_name("zenoh"))
#: A bound on a subscription reaching the server or an answer coming back, s (zenoh-cli's start
#: included; about a second on a quiet machine).
PATIENCE_S = 60.0
SOLVE = '{"x_mm": 19.8, "z_mm": 148.5}'


def _cli(server: ServerProcess, *args: str) -> list[str]:
    return [ZENOH, "--config", str(PROJECT_CONFIG_FILES["client"]), "--connect", server.endpoint, *args]


def _run(server: ServerProcess, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(_cli(server, *args), capture_output=True, text=True, timeout=60, check=False)


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with ServerProcess(
        tmp_path_factory.mktemp("zenoh-cli"), ["paper3.toml"], "--deadline-us", "100000"
    ) as proc:
        alive = _run(proc, "liveliness", "get", "-k", "pdq/*/alive", "-t", "2")
        for _ in range(60):  # bounded: a cold solver cache compiles first
            if "pdq/paper3/alive" in alive.stdout:
                break
            time.sleep(1.0)
            alive = _run(proc, "liveliness", "get", "-k", "pdq/*/alive", "-t", "2")
        assert "pdq/paper3/alive" in alive.stdout, proc.log()
        yield proc


def test_a_solve_sent_as_json_comes_back_as_a_solution_in_json(server):
    done = _run(
        server, "get", "-s", "pdq/paper3/solve", "--encoder", "pdqik", "--decoder", "pdqik", "-v", SOLVE
    )
    assert done.returncode == 0, done.stderr
    solution = json.loads(done.stdout)
    assert solution["status"] == "STATUS_OK" and solution["client_id"] == "zenoh-cli"
    assert solution["x_mm"] == pytest.approx(19.8, abs=1e-5) and solution["z_mm"] == pytest.approx(
        148.5, abs=1e-5
    )
    assert [len(s["cable_displacement_mm"]) for s in solution["sections"]] == [3, 3, 3]


def test_the_robots_description_reads_as_json(server):
    done = _run(server, "get", "-s", "pdq/paper3/info", "--decoder", "pdqik")
    assert done.returncode == 0, done.stderr
    info = json.loads(done.stdout)
    assert info["robot_id"] == "paper3" and [s["length_mm"] for s in info["sections"]] == [55.0] * 3


def _lines_until(lines: queue.Queue, found, timeout_s: float) -> list[str]:
    """Lines from ``lines`` until ``found(line)`` holds for one (bounded); all of them."""
    got: list[str] = []
    deadline = time.monotonic() + timeout_s
    while not (got and found(got[-1])):
        left = deadline - time.monotonic()
        if left <= 0:
            break
        with contextlib.suppress(queue.Empty):
            got.append(lines.get(timeout=min(left, 0.5)))
    return got


def test_subscribing_to_pdq_shows_the_servers_messages_as_json_and_a_put_target_is_answered(server):
    line = "{key} {value}"
    sub = subprocess.Popen(
        _cli(server, "subscribe", "-k", "pdq/**", "--decoder", "pdqik", "--line", line),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},  # each line as it is printed
    )
    lines: queue.Queue = queue.Queue()
    reader = threading.Thread(target=lambda: [lines.put(row) for row in sub.stdout], daemon=True)
    reader.start()
    try:
        # a status report shown: the subscription is live and reaches the server (10 Hz)
        rows = _lines_until(lines, lambda row: row.startswith("pdq/paper3/status "), PATIENCE_S)
        put = _run(server, "put", "-k", "pdq/paper3/target", "--encoder", "pdqik", "-v", SOLVE)
        assert put.returncode == 0, put.stderr
        rows += _lines_until(
            lines, lambda row: row.startswith("pdq/paper3/solution ") and '"zenoh-cli"' in row, PATIENCE_S
        )
    finally:
        sub.send_signal(signal.SIGINT)  # zenoh-cli's way out
        _, err = sub.communicate(timeout=PATIENCE_S)
        reader.join(timeout=PATIENCE_S)
    while not lines.empty():
        rows.append(lines.get())
    messages = {}
    for row in rows:
        key, _, value = row.rstrip("\n").partition(" ")
        messages.setdefault(key, []).append(json.loads(value))
    assert messages.get("pdq/paper3/status"), err  # 10 Hz reports, as JSON
    answers = [m for m in messages.get("pdq/paper3/solution", []) if m["client_id"] == "zenoh-cli"]
    assert answers and answers[0]["status"].startswith("STATUS_"), (messages.keys(), err)


def test_a_put_of_invalid_json_ends_zenoh_cli_with_one_named_line_and_status_2(server):
    done = _run(server, "put", "-k", "pdq/paper3/target", "--encoder", "pdqik", "-v", "{bad")
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr
    assert done.stderr.strip().splitlines() == [
        "zenoh --encoder pdqik: DecodeError: '{bad' is not a Target as JSON (Expecting property name "
        "enclosed in double quotes: line 1 column 2 (char 1)); write its fields, e.g. "
        '{"x_mm": 19.8, "y_mm": 0.0, "z_mm": 148.5}'
    ]
