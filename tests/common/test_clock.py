"""Absolute-deadline pacing: no drift, skipped ticks counted, sleep-then-spin reaches the deadline."""

from __future__ import annotations

import time

import pytest

from pdqik.common.clock import PeriodicSchedule, sleep_until, spin_ns_from_us
from pdqik.common.errors import ClockError, CommonError


def test_deadlines_are_start_plus_k_periods_however_late_each_tick_was():
    sched = PeriodicSchedule(1000.0, start_ns=10_000_000)
    assert sched.period_ns == 1_000_000
    for k, late_ns in enumerate([0, 300_000, 999_999, 5, 123_456]):
        deadline = sched.next_deadline_ns
        assert deadline == 10_000_000 + k * 1_000_000
        assert sched.advance(deadline + late_ns) == late_ns
    assert (sched.ticks, sched.skipped) == (5, 0)


def test_a_loop_more_than_a_period_late_skips_the_missed_deadlines_and_keeps_the_phase():
    sched = PeriodicSchedule(1000.0, start_ns=0)
    assert sched.advance(3_400_000) == 3_400_000  # deadline 0 taken 3.4 periods late
    assert sched.skipped == 3
    assert sched.next_deadline_ns == 4_000_000
    assert not sched.due(3_999_999)
    assert sched.due(4_000_000)


def test_sleep_until_returns_at_or_after_the_deadline():
    for spin_ns in (0, 300_000):
        deadline = time.monotonic_ns() + 2_000_000
        lateness = sleep_until(deadline, spin_ns)
        assert lateness >= 0
        assert time.monotonic_ns() >= deadline


def test_sleep_until_a_past_deadline_returns_at_once():
    deadline = time.monotonic_ns() - 1_000_000
    assert sleep_until(deadline, 300_000) >= 1_000_000


def test_wait_takes_ticks_on_schedule():
    sched = PeriodicSchedule(2000.0)
    first = sched.next_deadline_ns
    for _ in range(5):
        assert sched.wait(200_000) >= 0
    assert sched.ticks == 5
    assert sched.next_deadline_ns == first + (5 + sched.skipped) * sched.period_ns


@pytest.mark.parametrize("rate", [0, -5, float("nan"), True, "1000", 1e9])
def test_a_rate_outside_the_range_is_refused_with_the_value_and_the_range(rate):
    with pytest.raises(ClockError, match="rate_hz") as info:
        PeriodicSchedule(rate)
    assert repr(rate) in str(info.value)
    assert isinstance(info.value, CommonError)


@pytest.mark.parametrize("spin", [-1.0, 2e6, float("inf"), None])
def test_a_spin_window_outside_the_range_is_refused(spin):
    with pytest.raises(ClockError, match="spin_us"):
        spin_ns_from_us(spin)


def test_spin_window_converts_to_ns():
    assert spin_ns_from_us(300) == 300_000
    assert spin_ns_from_us(0.5) == 500


def test_a_phase_shift_moves_later_deadlines_once_and_keeps_them_absolute():
    sched = PeriodicSchedule(1000.0, start_ns=0)
    sched.advance(0)
    sched.shift_phase(500_000)
    assert sched.next_deadline_ns == 1_500_000 and sched.phase_shifts == 1
    sched.advance(1_500_000)
    assert sched.next_deadline_ns == 2_500_000
