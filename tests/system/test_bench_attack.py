"""`pdq-bench attack`, shortened: each attack against a real server while a 1 kHz pdq-haptic
client runs in a process of its own (the SIGSTOP is a real stop of the server process)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.system

TIMEOUT_S = 240.0
SHORT = ("--before-s", "1.5", "--after-s", "1.5")


#: The longest answer gap a victim may see in a test: the guide's "no client denied for longer
#: than a second"; the benchmark's targets (tens of ms) need a quiet machine.
GAP_BOUND_MS = 1000.0


def _attack(tmp_path, kind: str, *flags: str) -> dict:
    out = tmp_path / f"{kind}.json"
    cmd = [
        sys.executable,
        "-m",
        "pdqik.bench.cli",
        "attack",
        "--kind",
        kind,
        *SHORT,
        *flags,
        "--json",
        str(out),
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT_S, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "longest gap between its solutions" in done.stdout
    return json.loads(out.read_text())


def _no_kick(victim: dict) -> None:
    # no step: from the attack on, the force never rose by more than the victim's own motion
    # explains (stiffness x its command's step that tick) plus the ramp's rate; on a loaded
    # machine the victim lags and its spring renders a little more, which is no step
    assert victim["ticks_with_a_step_after"] == 0, victim
    assert victim["largest_step_excess_n"] <= 1e-9, victim
    assert victim["accounting"]["lost"] >= 0


def test_after_a_real_stop_of_the_server_the_force_ramps_back_in_and_never_exceeds_its_maximum(tmp_path):
    # the circle runs 5 mm beyond the reach: the spring pulls about 1 N all along
    fig = _attack(tmp_path, "stop", "--stop-s", "1.0", "--beyond-mm", "5")
    (victim,) = fig["victims"]
    _no_kick(victim)
    assert victim["force_max_before_n"] > 0.5
    assert victim["longest_gap_ms"] >= 900.0  # the stop itself: no answers while it lasts
    assert victim["accounting"]["expired"] + victim["accounting"]["superseded"] > 0  # the queue it left
    first = victim["first_forces_after_n"]
    assert first[0] < 0.01 * victim["force_max_before_n"] + 0.01  # no step: the ramp starts near 0
    assert victim["ramp_after_ms"] >= 200.0  # 250 ms from 0 to full, never faster (late ticks stretch it)


def test_a_crafted_16_mb_payload_is_dropped_and_a_60_kb_one_answered_too_large(tmp_path):
    fig = _attack(tmp_path, "payload")
    (victim,) = fig["victims"]
    _no_kick(victim)
    # never denied for a second (the 20 ms target is the bench's figure, on a quiet machine; a
    # loaded one's scheduler alone makes gaps of 100 ms)
    assert victim["longest_gap_ms"] < GAP_BOUND_MS
    assert any("TOO_LARGE" in k for k in fig["attack"]["replies"])
    assert fig["server_counters"]["too_large"] == 1


def test_over_long_strings_are_answered_too_large_and_never_echoed_whole(tmp_path):
    fig = _attack(tmp_path, "strings")
    (victim,) = fig["victims"]
    _no_kick(victim)
    replies = fig["attack"]["replies"]
    assert sum(n for k, n in replies.items() if "TOO_LARGE" in k) == 2
    assert all(int(k.split("(")[1].split("-")[0]) < 400 for k in replies)  # messages stay short


def test_a_query_flood_is_answered_busy_and_the_stream_keeps_its_answers(tmp_path):
    fig = _attack(tmp_path, "queries", "--queries", "500")
    (victim,) = fig["victims"]
    _no_kick(victim)
    assert victim["longest_gap_ms"] < GAP_BOUND_MS
    replies = fig["attack"]["replies"]
    assert replies.get("reply_err BUSY", 0) > 0 and sum(replies.values()) == 500
    assert fig["server_counters"]["queries_busy"] == replies["reply_err BUSY"]


def test_two_haptic_clients_on_one_robot_each_account_only_their_own_answers(tmp_path):
    fig = _attack(tmp_path, "two-clients")
    a, b = fig["victims"]
    assert a["client_id"] != b["client_id"]
    for v in (a, b):
        _no_kick(v)
        acc = v["accounting"]
        # its own targets answered (how many a loaded or pinned machine supersedes or drops is the
        # benchmark's figure), never made up from the other client's
        assert acc["lost"] >= 0 and acc["answered"] > 0, acc
        assert v["others_answers_ignored"] > 500  # it saw the other's answers and took none


def test_no_attack_is_the_baseline_with_the_cpu_each_process_used(tmp_path):
    fig = _attack(tmp_path, "none", "--stuck-s", "1.0")
    assert fig["attack"]["description"] == "no attack: the victim alone for 1 s"
    assert fig["attack"]["replies"] == {}
    cpu = fig["attack"]["details"]["cpu"]
    assert cpu["cpus"] >= 1 and set(cpu) >= {"server_cpus", "bench_cpus", "machine_busy_share"}
    # the server streams at 1 kHz meanwhile; a CPU share is at most every CPU of the machine
    assert 0.0 < cpu["server_cpus"] <= os.cpu_count()
    assert 0.0 < cpu["machine_busy_share"] <= 1.0
    (victim,) = fig["victims"]
    assert victim["accounting"]["answered"] > 0
