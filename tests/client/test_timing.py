"""Round trips and one-way estimates from the four time stamps."""

from __future__ import annotations

import math

import pytest

from pdqik.client.timing import RoundTrip, RoundTripStats


def test_round_trip_splits_into_server_and_network_time():
    t = RoundTrip(
        sequence=1,
        client_send_ns=1_000,
        server_receive_ns=51_000,
        server_send_ns=61_000,
        client_receive_ns=100_000,
    )
    assert t.round_trip_us == pytest.approx(99.0)
    assert t.server_time_us == pytest.approx(10.0)
    assert t.network_us == pytest.approx(89.0)


def test_clock_offset_is_recovered_for_symmetric_legs():
    offset = 5_000_000_000  # server clock 5 s ahead
    t = RoundTrip(1, 0, 40_000 + offset, 50_000 + offset, 90_000)
    assert t.clock_offset_ns == pytest.approx(offset)
    w = RoundTripStats()
    w.add(t)
    assert w.one_way_us(t) == pytest.approx((40.0, 40.0))


def test_offset_comes_from_the_least_queued_round_trip():
    w = RoundTripStats()
    w.add(RoundTrip(1, 0, 500_000, 510_000, 520_000))  # queued on the way up
    w.add(RoundTrip(2, 0, 30_000, 40_000, 70_000))  # clean
    assert w.clock_offset_ns() == pytest.approx(0.0)


def test_percentiles_cover_the_whole_run_and_an_empty_run_is_nan():
    w = RoundTripStats()
    assert math.isnan(w.percentiles_us()["p50"])
    w.add(RoundTrip(0, 0, 0, 0, 6_600_000_000))  # a 6.6 s stall early in the run
    for k in range(20_000):
        w.add(RoundTrip(k + 1, 0, 0, 0, 100_000))
    assert len(w) == 20_001  # nothing falls out
    assert w.percentiles_us()["p50"] == pytest.approx(100.0, rel=0.01)
    assert w.percentiles_us()["max"] == pytest.approx(6.6e6)  # the stall stays in the summary


def test_the_histogram_pools_with_another_run():
    from pdqik.common.statistics import histogram_percentiles

    a, b = RoundTripStats(), RoundTripStats()
    a.add(RoundTrip(1, 0, 0, 0, 100_000))
    b.add(RoundTrip(1, 0, 0, 0, 300_000))
    assert histogram_percentiles([a.histogram(), b.histogram()]).max_us == pytest.approx(300.0)
