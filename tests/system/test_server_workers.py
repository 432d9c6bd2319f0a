"""pdq-server --workers: one worker process per robot behind a router, supervised by the parent."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import zenoh

from pdqik.bench.proc_stats import command_line, descendants
from pdqik.client.connection import ClientOptions, RobotClient
from pdqik.common.processes import kill_child, stop_child
from pdqik.proto.codec import decode_error_reply, encode_target
from pdqik.proto.keys import RobotKeys
from pdqik.proto.pose import Pose
from pdqik.proto.router_process import RouterProcess
from pdqik.proto.status import WireStatus
from pdqik.proto.transport import TransportOptions, open_from_options

from loopback import endpoint, free_port, wait_for

pytestmark = pytest.mark.system

REPO = Path(__file__).resolve().parents[2]
STARTUP_S = 120.0  # two workers and a router start at once on 2 shared cores; a cold cache compiles
ROBOTS = ("paper3", "uniform4")
#: Busy-polling workers would take both cores from the router and this client (see
#: test_routed_deployment.py); sleeping between polls leaves them their share.
QUIET = ("--busy-hold-s", "0", "--log-every-s", "0")
TARGETS = 200


def _start(tmp: Path, *flags: str) -> tuple[subprocess.Popen, Path, Path]:
    log, stats = tmp / "parent.log", tmp / "stats.json"
    cmd = [sys.executable, "-m", "pdqik.server.runtime.app", *QUIET, "--stats-json", str(stats), *flags]
    for name in ROBOTS:
        cmd += ["--robot", str(REPO / "robots" / f"{name}.toml")]
    with open(log, "wb") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT)
    return proc, log, stats


def _steer_both(ep: str) -> list[dict]:
    """Every robot steered for TARGETS ticks from one session; each client's accounting."""
    session = open_from_options(
        TransportOptions(role="client", mode="client", connect=(ep,)), timeout_s=STARTUP_S
    )
    with session:
        clients = [RobotClient(ClientOptions(r), session=session) for r in ROBOTS]
        for c in clients:
            c.wait_for_server(STARTUP_S)
        infos = [c.info(timeout_s=10.0) for c in clients]
        assert infos[0].server_id != infos[1].server_id  # two processes
        poses = [Pose((0.12 * i.total_length_mm, 0.0, 0.9 * i.total_length_mm)) for i in infos]
        for c, pose in zip(clients, poses, strict=True):
            c.approach(pose, timeout_s=20.0)
        for _ in range(TARGETS):
            for c, pose in zip(clients, poses, strict=True):
                c.send_target(pose)
            time.sleep(0.002)
        for c in clients:
            wait_for(lambda c=c: c.accounting()["lost"] == 0, 5.0)
        out = [c.accounting() for c in clients]
        for c in clients:
            c.close()
    return out


def _unknown_robot_replies(ep: str) -> int:
    """How many ErrorReplies one Target for a robot nobody serves gets (waiting 2 s for them)."""
    keys = RobotKeys.for_robot("nobody")
    session = open_from_options(TransportOptions(role="client", mode="client", connect=(ep,)))
    with session:
        errors = session.declare_subscriber(keys.error, zenoh.handlers.FifoChannel(16))
        time.sleep(0.3)  # the subscription reaches the router
        session.put(
            keys.target, encode_target("nobody", 1, Pose((0.0, 0.0, 100.0)), time.monotonic_ns(), "probe")
        )
        time.sleep(2.0)  # the watcher answers at a tick; a second answer would come as soon
        replies = [decode_error_reply(s.payload.to_bytes()) for s in iter(errors.try_recv, None)]
    assert all(r.status == WireStatus.UNKNOWN_ROBOT for r in replies), replies
    return len(replies)


def _workers_of(parent: subprocess.Popen) -> dict[str, int]:
    found = {}
    for pid in descendants(parent.pid):
        words = command_line(pid)
        if "pdqik.proto.router" in words:
            found["router"] = pid
        elif "pdqik.server.runtime.app" in words:
            found[next(Path(w.split("=", 1)[1]).stem for w in words if w.startswith("--robot="))] = pid
    return found


def _all_started(parent: subprocess.Popen) -> dict[str, int] | None:
    found = _workers_of(parent)
    return found if len(found) == 3 else None


def _gone(pids: list[int], timeout_s: float = 15.0) -> bool:
    return bool(wait_for(lambda: not any(command_line(p) for p in pids), timeout_s, interval_s=0.05))


def test_two_workers_behind_the_router_they_start_answer_one_client_and_merge_their_stats(tmp_path):
    ep = endpoint(free_port())
    parent, log, stats_path = _start(tmp_path, "--workers", "2", "--listen", ep)
    try:
        accounts = _steer_both(ep)
        assert _unknown_robot_replies(ep) == 1  # one worker answers, not each of them
        children = _workers_of(parent)
        assert set(children) == {"router", *ROBOTS}, children
        assert stop_child(parent, 30.0, signal.SIGINT) == 0, log.read_text()  # passed on to the workers
    finally:
        kill_child(parent)
    assert _gone(list(children.values())), log.read_text()
    for acc in accounts:
        assert acc["sent"] == acc["answered"] + acc["superseded"] + acc["rejected"] + acc["lost"]
        assert acc["answered"] >= 0.5 * TARGETS and acc["rejected"] == 0, acc
    stats = json.loads(stats_path.read_text())
    assert stats["layout"] == "workers" and set(stats["robots"]) == set(ROBOTS)
    for acc, robot in zip(accounts, ROBOTS, strict=True):
        counters = stats["robots"][robot]["counters"]
        assert counters["answered"] >= acc["answered"] and counters["received"] >= acc["sent"] - acc["lost"]
    workers = stats["workers"]
    assert [w["robots"] for w in workers] == [[r] for r in ROBOTS]
    assert all(w["exit_code"] == 0 and w["stats"]["cpu"]["serving"]["user_s"] >= 0 for w in workers)
    assert stats["router"]["started_here"] and stats["router"]["exit_code"] == 0
    text = log.read_text()
    assert "worker 0 (paper3): pid" in text and "--mode client" in text


def test_a_worker_that_dies_stops_the_deployment_and_the_parent_exits_1_naming_it(tmp_path):
    ep = endpoint(free_port())
    parent, log, _ = _start(tmp_path, "--workers", "2", "--listen", ep, "--worker-cpus", "off")
    try:
        children = wait_for(lambda: _all_started(parent), STARTUP_S, 0.1)
        assert children, log.read_text()
        subprocess.run(["kill", "-KILL", str(children["uniform4"])], check=True)
        assert parent.wait(timeout=30.0) == 1
    finally:
        kill_child(parent)
    assert _gone(list(children.values())), log.read_text()
    assert "worker 1 (uniform4), pid" in log.read_text() and "exited with status -9" in log.read_text()


def test_workers_reach_a_router_of_yours_and_die_with_their_parent(tmp_path):
    ep = endpoint(free_port())
    with RouterProcess(ep, tmp_path / "router.log") as router:
        router.wait_ready()
        # two workers whatever the CPUs (--workers auto starts one per CPU: one when pinned)
        parent, log, _ = _start(tmp_path, "--workers", "2", "--mode", "client", "--connect", ep)
        try:
            accounts = _steer_both(ep)
            children = _workers_of(parent)
            assert "router" not in children and children, children
            kill_child(parent)  # SIGKILL: no chance to stop them itself
        finally:
            kill_child(parent)
        assert _gone(list(children.values())), log.read_text()
        assert router.proc.poll() is None  # a router of yours is left alone
    assert all(acc["answered"] > 0 for acc in accounts), accounts


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--workers", "3"], "--workers 3 for 2 robot(s)"),
        (["--workers", "lots"], "argument --workers: 'lots' is not a count or 'auto'"),
        (["--worker-cpus", "0,1"], "--worker-cpus 0,1 belongs to --workers"),
        (["--workers", "2", "--cpu", "0"], "--cpu pins one loop thread"),
    ],
)
def test_flags_that_do_not_go_with_workers_are_usage_errors_naming_the_flag(tmp_path, flags, message):
    parent, log, _ = _start(tmp_path, *flags)
    try:
        assert parent.wait(timeout=60.0) == 2
    finally:
        kill_child(parent)
    text = log.read_text()
    assert text.startswith("usage: pdq-server") and message in text, text
