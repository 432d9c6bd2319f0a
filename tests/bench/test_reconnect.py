"""The reconnect benchmark's figures: fresh answers after a kill, losses attributed to outages."""

from __future__ import annotations

from pdqik.bench.reconnect import READY_TARGET_MS, Restart, first_fresh, lost_outside, outage_start, passed

MS = 1_000_000


def test_the_fresh_answer_after_a_kill_is_the_first_to_a_target_sent_after_it():
    # (arrival, send): answers in flight at the kill arrive after it, and are not fresh
    arrivals = [(100 * MS, 99 * MS), (1002 * MS, 999 * MS), (2300 * MS, 2299 * MS), (2301 * MS, 1001 * MS)]
    assert first_fresh(arrivals, 1000 * MS) == 2300 * MS
    assert first_fresh(arrivals, 3000 * MS) == 0  # none came
    assert outage_start(arrivals, 1000 * MS) == 99 * MS  # the newest target answered before the kill
    assert outage_start(arrivals, 50 * MS) == 0


def test_a_restart_reports_its_outage_start_and_ready_to_fresh_answer():
    r = Restart("router", kill_ns=1000 * MS, restart_ns=2000 * MS, ready_ns=2100 * MS, fresh_ns=2150 * MS)
    assert r.figures() == {
        "kind": "router",
        "outage_ms": 1150.0,
        "restart_to_ready_ms": 100.0,
        "ready_to_fresh_ms": 50.0,
        "within_target": True,
    }
    late = Restart("server", 0, 0, 0, int((READY_TARGET_MS + 1) * MS)).figures()
    assert late["within_target"] is False
    none = Restart("client", 0, 0, 0, 0).figures()
    assert none["ready_to_fresh_ms"] is None and none["within_target"] is False


def test_losses_count_against_the_run_only_outside_the_outages():
    outages = [(1000 * MS, 2000 * MS)]  # (newest target answered before the kill, first fresh answer]
    sent = [999 * MS, 1000 * MS, 1001 * MS, 1500 * MS, 2000 * MS, 2500 * MS]
    assert lost_outside(sent, outages) == 3  # sent before the outage began, and after it ended


def test_a_run_passes_only_with_a_fresh_answer_everywhere_and_no_loss_outside_outages():
    fig = {
        "restarts": [{"ready_to_fresh_ms": 10.0}, {"ready_to_fresh_ms": 20.0}],
        "client_a": {"lost_outside_outages": 0},
        "client_b_restarted": {"lost": 0},
    }
    assert passed(fig)
    fig["restarts"][1]["ready_to_fresh_ms"] = None
    assert not passed(fig)
