"""pdq-bench reconnect, short: the router, the server and a client killed and restarted through
a router; each side reconnects by itself, the stream resumes, the counts reconcile."""

from __future__ import annotations

import argparse

import pytest

from pdqik.bench.reconnect import DEFAULT_ROBOT, passed, run_reconnect

pytestmark = pytest.mark.system

#: The target is READY_TARGET_MS (1 s; measured ~50 ms, see the README); a test on the shared
#: 2-vCPU machine asserts a looser bound so that a busy moment does not fail it.
LOOSE_READY_MS = 2000.0


def test_after_each_restart_the_stream_resumes_by_itself_with_every_loss_in_an_outage(capsys):
    args = argparse.Namespace(robot=DEFAULT_ROBOT, outage_s=0.5, settle_s=1.0, json=None)
    fig = run_reconnect(args)
    for r in fig["restarts"]:
        print(
            f"{r['kind']}: outage {r['outage_ms']} ms, start->ready {r['restart_to_ready_ms']:.0f} ms, "
            f"ready->first fresh answer {r['ready_to_fresh_ms']} ms"
        )
    assert [r["kind"] for r in fig["restarts"]] == ["router", "server", "client"]
    assert fig["client_a"]["lost_outside_outages"] == 0, fig["client_a"]
    assert fig["client_b_restarted"]["lost"] == 0, fig["client_b_restarted"]
    assert passed(fig), fig["restarts"]
    for r in fig["restarts"]:
        assert r["ready_to_fresh_ms"] is not None and r["ready_to_fresh_ms"] <= LOOSE_READY_MS, r
        assert r["outage_ms"] >= 500.0  # the process was really away for the outage
    acc = fig["client_a"]["accounting"]
    assert acc["sent"] == acc["answered"] + acc["superseded"] + acc["rejected"] + acc["lost"]
    assert acc["lost"] > 0  # targets sent while the router or the server was away
    assert fig["client_a"]["longest_gap_during_client_restart_ms"] < 500.0  # B's restart leaves A alone
    assert fig["client_b_restarted"]["accounting"]["answered"] > 0
