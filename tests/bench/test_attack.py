"""The attack figures: the longest gap between a victim's solutions and its forces around the attack."""

from __future__ import annotations

import pytest

from pdqik.bench.attack import FORCE_TOLERANCE_N, RAMP_SKIP_S, victim_figures
from pdqik.proto.status import WireStatus

MS = 1_000_000
OK, EXPIRED = int(WireStatus.OK), int(WireStatus.EXPIRED)


BOUND = {"stiffness_n_per_mm": 0.5, "rise_per_tick_n": 0.012}


def _result(ticks, forces, arrivals, steps=None):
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
    return {
        "client_id": "v",
        "summary": summary,
        "tick_ns": ticks,
        "forces_n": forces,
        "arrivals": arrivals,
        "command_step_mm": steps if steps is not None else [0.0] * len(ticks),
        "step_bound": BOUND,
    }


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


def test_a_rise_is_a_step_only_beyond_what_the_hands_motion_and_the_ramp_explain():
    ticks = [k * MS for k in range(6)]
    # rises: +0.012 (the ramp), +0.017 with a 0.01 mm step (0.005 + 0.012), +0.5 at once, a fall
    forces = [0.0, 0.012, 0.029, 0.529, 0.3, 0.3]
    steps = [0.0, 0.0, 0.01, 0.0, 0.0, 0.0]
    fig = victim_figures(_result(ticks, forces, [], steps), {"start_ns": 0, "end_ns": 6 * MS})
    assert fig["ticks_with_a_step_after"] == 1
    assert fig["largest_step_excess_n"] == pytest.approx(0.5 - 0.012)
    assert fig["step_bound"] == BOUND
