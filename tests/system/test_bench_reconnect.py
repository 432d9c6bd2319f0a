"""pdq-bench reconnect, short: the router, the server and a client killed and restarted through
a router; each side reconnects by itself, the stream resumes, the counts reconcile."""

from __future__ import annotations

import argparse

import pytest

from pdqik.bench.reconnect import DEFAULT_ROBOT, run_reconnect

pytestmark = pytest.mark.system


def test_after_each_restart_the_stream_resumes_by_itself_and_every_target_is_accounted_for(capsys):
    args = argparse.Namespace(robot=DEFAULT_ROBOT, outage_s=0.5, settle_s=1.0, json=None)
    fig = run_reconnect(args)
    for r in fig["restarts"]:
        print(
            f"{r['kind']}: outage {r['outage_ms']} ms, start->ready {r['restart_to_ready_ms']:.0f} ms, "
            f"ready->first fresh answer {r['ready_to_fresh_ms']} ms"
        )
    print(fig["client_a"], fig["client_b_restarted"])
    assert [r["kind"] for r in fig["restarts"]] == ["router", "server", "client"]
    for r in fig["restarts"]:
        # a fresh answer (to a target sent after the kill) came by itself after each restart;
        # how soon (about 50 ms on a quiet machine, the README's figure) is the benchmark's
        assert r["ready_to_fresh_ms"] is not None, r
    for r in fig["restarts"][:2]:
        assert r["outage_ms"] >= 500.0  # the process was really away for the outage
    acc = fig["client_a"]["accounting"]
    assert acc["sent"] == acc["answered"] + acc["superseded"] + acc["rejected"] + acc["lost"]
    assert acc["lost"] > 0  # targets sent while the router or the server was away
    # Losses outside the outages, client B's losses and A's longest gap while B restarted are
    # figures of the machine's load (targets go under congestion control DROP): printed above.
    assert fig["client_b_restarted"]["accounting"]["answered"] > 0
