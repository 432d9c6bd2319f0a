"""The stream client's arrival log: the first arrival, bounded gaps, send times in a ring."""

from __future__ import annotations

import time

from pdqik.bench.stream_client import GAP_NS, MAX_GAPS, ArrivalLog


def test_the_log_keeps_the_first_arrival_and_only_gaps_longer_than_the_threshold():
    log = ArrivalLog(window=8)
    log.arrived(None)  # the solution itself is not read
    first = log.first_ns
    time.sleep(GAP_NS / 1e9 * 1.5)
    log.arrived(None)
    log.arrived(None)
    assert log.first_ns == first and len(log.gaps) == 1
    before, after = log.gaps[0]
    assert before == first and after - before > GAP_NS


def test_the_gaps_are_capped_and_send_times_live_in_a_fixed_ring():
    log = ArrivalLog(window=4)
    log.first_ns = log.last_ns = 1
    for k in range(MAX_GAPS + 10):
        log.last_ns = -(k + 1) * GAP_NS * 2  # every next arrival far after the previous one
        log.arrived(None)
    assert len(log.gaps) == MAX_GAPS
    for q in range(1, 10):
        log.sent(q, q * 100)
    assert list(log.send_ns) == [800, 900, 600, 700]  # sequence q lands in slot q % 4
