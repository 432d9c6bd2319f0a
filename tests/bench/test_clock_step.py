"""The clock-step scenarios: the stamps each fault writes and how a run of EXPIRED answers is read."""

from __future__ import annotations

import math

from pdqik.bench.clock_step import FAULTS, ClockFault, _figures
from pdqik.proto.status import WireStatus

MS = 1_000_000
EXP, OK = WireStatus.EXPIRED, WireStatus.OK


def test_each_fault_writes_good_stamps_before_it_and_its_own_from_it():
    by = {f.name: f for f in FAULTS}
    assert by["back-1s"].stamp(5 * MS, 10, 20) == 5 * MS
    assert by["back-1s"].stamp(5 * MS, 20, 20) == 5 * MS - 1000 * MS
    assert by["back-1s"].stamp(5 * MS, 30, 20) == 5 * MS - 1000 * MS  # a step lasts
    assert by["spike-1s"].stamp(5 * MS, 20, 20) == 5 * MS + 1000 * MS
    assert by["spike-1s"].stamp(5 * MS, 21, 20) == 5 * MS  # a spike does not
    assert by["future-first"].at_start and not by["back-5ms"].at_start


def _run(statuses: list[WireStatus], fault_seq: int = 1) -> dict:
    sent = {k + 1: k * MS for k in range(len(statuses))}  # 1 kHz
    return _figures(ClockFault("x"), {k + 1: int(st) for k, st in enumerate(statuses)}, sent, fault_seq)


def test_the_recovery_is_the_end_of_the_run_of_expired_answers_the_fault_starts():
    fig = _run([OK] * 10 + [EXP] * 300 + [OK] * 700, fault_seq=11)
    assert fig["recovery_ms"] == 300.0 and fig["recovered"] and fig["expired_after"] == 300


def test_an_expired_answer_long_after_the_fault_is_the_machines_not_the_faults():
    fig = _run([OK] * 10 + [OK] * 500 + [EXP] + [OK] * 1000, fault_seq=11)
    assert fig["recovery_ms"] == 0.0 and fig["expired_after"] == 1 and fig["expired_later_than_1s"] == 0


def test_a_client_never_answered_again_has_not_recovered():
    fig = _run([OK] * 10 + [EXP] * 100, fault_seq=11)
    assert math.isinf(fig["recovery_ms"]) and not fig["recovered"]
