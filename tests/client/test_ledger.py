"""The client's bounded, thread-safe ledger of what became of each target."""

from __future__ import annotations

import threading

import pytest

from pdqik.client.errors import ClientOptionsError
from pdqik.client.ledger import ANSWERED, REJECTED, SUPERSEDED, SequenceLedger


def test_sequences_start_at_one_and_every_fate_is_counted_once():
    ledger = SequenceLedger(window=8)
    assert [ledger.next_sequence() for _ in range(5)] == [1, 2, 3, 4, 5]
    assert ledger.mark(5, ANSWERED) and ledger.mark(3, SUPERSEDED) and ledger.mark(4, REJECTED)
    assert not ledger.mark(5, SUPERSEDED)  # a second fate changes nothing
    acc = ledger.accounting()
    assert acc == {"sent": 5, "answered": 1, "superseded": 1, "rejected": 1, "lost": 2}
    assert ledger.duplicates == 1


def test_fates_outside_the_window_or_never_sent_are_ignored_so_lost_never_goes_negative():
    ledger = SequenceLedger(window=4)
    for _ in range(10):
        ledger.next_sequence()
    assert not ledger.mark(6, ANSWERED)  # left the window (7..10 are kept)
    assert not ledger.mark(11, ANSWERED)  # never sent (another client's small number)
    assert not ledger.mark(0, ANSWERED)
    assert ledger.out_of_window == 3 and ledger.accounting()["lost"] == 10


def test_the_unresolved_sequences_are_those_in_the_window_without_a_fate():
    ledger = SequenceLedger(window=4)
    assert ledger.unresolved() == []
    for _ in range(6):
        ledger.next_sequence()
    ledger.mark(4, ANSWERED)
    ledger.mark(6, SUPERSEDED)
    assert ledger.unresolved() == [3, 5]  # 1 and 2 left the window


def test_concurrent_writers_count_each_sequence_once():
    ledger = SequenceLedger(window=1 << 16)
    for _ in range(20_000):
        ledger.next_sequence()

    def mark_all(fate):
        for q in range(1, 20_001):
            ledger.mark(q, fate)

    threads = [threading.Thread(target=mark_all, args=(f,)) for f in (ANSWERED, SUPERSEDED, ANSWERED)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=30.0)
    acc = ledger.accounting()
    assert acc["answered"] + acc["superseded"] == 20_000 and acc["lost"] == 0
    assert ledger.duplicates == 40_000


def test_a_window_below_one_is_refused():
    with pytest.raises(ClientOptionsError, match=r"ledger window = 0, allowed an integer >= 1"):
        SequenceLedger(window=0)
