"""The fuzz's inputs are seeded and valid for Zenoh; its reconciliation names each check."""

from __future__ import annotations

import random

import zenoh

from pdqik.bench.fuzz import _reconcile, fuzz_keys, fuzz_payloads, mutate


def test_the_same_seed_gives_the_same_mutations():
    a = [mutate(random.Random(3), b"\x08\x02\x12\x06paper3") for _ in range(1)]
    b = [mutate(random.Random(3), b"\x08\x02\x12\x06paper3") for _ in range(1)]
    assert a == b
    assert len(list(fuzz_payloads(random.Random(1), "paper3", 50))) == 50


def test_every_fuzzed_key_is_a_zenoh_key_expression_under_the_robot():
    keys = fuzz_keys(random.Random(5), "pdq/paper3", 300)
    assert len(keys) > 250
    assert all(k.startswith("pdq/paper3/") and zenoh.KeyExpr(k) is not None for k in keys)
    assert any("*" in k for k in keys) and any(k.endswith("/target") for k in keys)


def test_a_lost_answer_fails_the_reconciliation_by_name():
    sent = {"target_puts": 10, "key_puts_on_target": 2}
    counters = {"received": 12, "answered": 5, "superseded": 3, "rejected": 4}
    ok = _reconcile(sent, {"solutions": 5, "errors": 4}, counters, 0)
    assert ok["reconciled"]
    bad = _reconcile(sent, {"solutions": 4, "errors": 4}, counters, 0)
    assert not bad["reconciled"] and not bad["checks"]["every_answer_arrived"]
