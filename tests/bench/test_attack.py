"""The attack figures: the longest gap between a victim's solutions and its forces around the attack."""

from __future__ import annotations

import pytest

from pdqik.bench.attack import FORCE_TOLERANCE_N, RAMP_SKIP_S, victim_figures
from pdqik.proto.status import WireStatus

MS = 1_000_000
OK, EXPIRED = int(WireStatus.OK), int(WireStatus.EXPIRED)


def _result(ticks, forces, arrivals):
    summary = {
        "sent": 10,
        "answered": 9,
        "superseded": 1,
        "rejected": 0,
        "lost": 0,
        "expired": 1,
        "others_answers": 0,
        "force_mean_n": 0.0,
        "ramp_ticks": 0,
        "round_trip_us": {},
    }
    return {"client_id": "v", "summary": summary, "tick_ns": ticks, "forces_n": forces, "arrivals": arrivals}


def test_the_gap_counts_only_rendered_answers_and_the_edges_of_the_window():
    start, end = 1000 * MS, 1100 * MS
    arrivals = [(1010 * MS, OK), (1040 * MS, EXPIRED), (1080 * MS, OK)]
    fig = victim_figures(_result([], [], arrivals), {"start_ns": start, "end_ns": end - 500 * MS})
    # window 1000..1100 ms (+500 ms after the end): the expired answer does not close the gap
    assert fig["longest_gap_ms"] == pytest.approx(70.0)
    # but it is an answer: the server did not stand still (any status: 1040 -> 1080 ms)
    assert fig["longest_answer_gap_ms"] == pytest.approx(40.0)


def test_forces_after_the_attack_are_compared_with_the_normal_maximum_after_the_ramp():
    skip = int(RAMP_SKIP_S * 1e9)
    ticks = [0, skip + 1, skip + 2, skip + 10, skip + 11]
    forces = [2.5, 0.01, 0.012, 0.012 + FORCE_TOLERANCE_N / 2, 0.5]  # the first is inside the ramp
    fig = victim_figures(_result(ticks, forces, []), {"start_ns": skip + 5, "end_ns": skip + 6})
    assert fig["force_max_before_n"] == 0.012
    assert fig["force_max_after_n"] == 0.5 and fig["ticks_over_normal_max_after"] == 1
