"""A stuck peer costs only itself: `pdq-bench attack --kind stuck-peer`, shortened. A session sends
500 info queries/s through a link that stopped reading towards it (bench/stuck_peer.py) beside a
1 kHz pdq-haptic victim, in peer mode and through pdq-router. Before the fix every reply to it
waited for room in its full transmit queue for Zenoh's wait_before_close (5 s): the server's loop
(peer mode) or the router (routed) stood still and the victim went 5 s and more without an answer
(this test on main d8abb9d: 7724 ms in peer mode, 5056 ms through pdq-router). The
bound here is generous for the shared 2-vCPU machine and far from that; the benchmark prints the
real figures (issue 20's target: < 50 ms)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.system

TIMEOUT_S = 480.0  # a machine pinned to one core: the approach alone may take a minute
#: How long the peer stays stuck, s: its link's transmit queue fills within ~1 s of it on a quiet
#: machine (a few seconds on a loaded one), and a blocked reply then waits 5 s.
STUCK_S = "10"
#: The longest gap between the victim's answers (of any status) allowed, ms (before the fix: about
#: 5000 ms, Zenoh's wait_before_close; after it, up to ~1100 ms seen while the whole suite loaded
#: the 2 vCPUs). Any status: on a loaded machine a stretch of EXPIRED answers is the age rules'
#: doing, not a server or router that stood still.
LOOSE_GAP_MS = 2500.0


def _stuck_peer(tmp_path, *flags: str, kind: str = "stuck-peer", stuck_s: str = STUCK_S) -> dict:
    out = tmp_path / f"{kind}.json"
    cmd = [sys.executable, "-m", "pdqik.bench.cli", "attack", "--kind", kind, "--stuck-s", stuck_s]
    cmd += ["--before-s", "1.0", "--after-s", "1.0", *flags, "--json", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT_S, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    print(done.stdout)
    return json.loads(out.read_text())


def _isolated(fig: dict) -> None:
    peer = fig["attack"]["details"]["stuck_peer"]["peer"]
    assert peer["sent"] >= 300 and peer["replies"] + peer["errors"] <= 50  # it asked, and was stuck
    (victim,) = fig["victims"]
    assert victim["longest_answer_gap_ms"] < LOOSE_GAP_MS, victim
    assert victim["accounting"]["answered"] > 1000
    cpu = fig["attack"]["details"]["cpu"]  # who used the machine meanwhile
    assert cpu["server_cpus"] > 0.0 and cpu["stuck_peer_cpus"] > 0.0


def test_a_stuck_querier_in_peer_mode_leaves_the_server_loop_serving_the_stream(tmp_path):
    fig = _stuck_peer(tmp_path)
    _isolated(fig)
    held = fig["server_loop"]["nonblocking"]
    assert held["replies_handed"] == held["replies_done"] > 0  # every reply went through the Replier
    # and even that thread was not held for Zenoh's wait_before_close (5 s): the replies to the stuck
    # peer were dropped (its queries are rewritten DROP), not waited on
    assert held["reply_longest_ms"] < LOOSE_GAP_MS


def test_a_stuck_client_of_pdq_router_leaves_the_router_forwarding_the_stream(tmp_path):
    fig = _stuck_peer(tmp_path, "--via-router")
    assert fig["via_router"]
    _isolated(fig)


def test_the_reading_peer_control_gets_its_replies_and_counts_its_cpu(tmp_path):
    # the same peer and queries through a link that keeps reading: what the queries cost, unstuck
    fig = _stuck_peer(tmp_path, kind="reading-peer", stuck_s="2")
    assert "that reads its replies (the control)" in fig["attack"]["description"]
    peer = fig["attack"]["details"]["stuck_peer"]["peer"]
    assert peer["sent"] >= 100 and peer["replies"] >= 0.5 * peer["sent"], peer  # (late ones: load)
    assert fig["attack"]["details"]["cpu"]["stuck_peer_cpus"] > 0.0
