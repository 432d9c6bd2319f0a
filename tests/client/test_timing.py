"""Round trips and one-way estimates from the four time stamps."""

from __future__ import annotations

import math

import pytest

from pdqik.client.timing import RoundTrip, RoundTripWindow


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
    w = RoundTripWindow()
    w.add(t)
    assert w.one_way_us(t) == pytest.approx((40.0, 40.0))


def test_offset_comes_from_the_least_queued_round_trip():
    w = RoundTripWindow()
    w.add(RoundTrip(1, 0, 500_000, 510_000, 520_000))  # queued on the way up
    w.add(RoundTrip(2, 0, 30_000, 40_000, 70_000))  # clean
    assert w.clock_offset_ns() == pytest.approx(0.0)


def test_percentiles_of_the_window_and_an_empty_window():
    w = RoundTripWindow(size=3)
    assert math.isnan(w.percentiles_us()["p50"])
    for k, rt_us in enumerate((100, 200, 300, 400)):
        w.add(RoundTrip(k, 0, 0, 0, rt_us * 1_000))
    assert len(w) == 3  # the oldest fell out
    assert w.percentiles_us()["p50"] == pytest.approx(300.0)
    assert w.percentiles_us()["max"] == pytest.approx(400.0)
