"""The phase keeper: ticks move to the quietest stretch before them, only when ticks are late,
at most once a second, and never where the targets arrive."""

from __future__ import annotations

import random

from pdqik.common.clock import PeriodicSchedule
from pdqik.server.runtime.phase import BINS, GUARD_BINS, LATE_NS, WINDOW_TICKS, PhaseKeeper

PERIOD_NS = 1_000_000


def _window(
    keeper: PhaseKeeper, sched: PeriodicSchedule, now_ns: int, late_every: int, arrivals_ahead_ns: list[int]
) -> bool:
    """One window of ticks; each tick, targets arrive the given times before the next tick."""
    moved = False
    for i in range(WINDOW_TICKS):
        for ahead in arrivals_ahead_ns:
            keeper.arrival(sched.next_deadline_ns - ahead, sched.next_deadline_ns)
        late = LATE_NS + 1 if late_every and i % late_every == 0 else 0
        moved = keeper.tick(sched, now_ns, late) or moved
    return moved


def _ahead_after(sched_before: int, sched_after: int, ahead_ns: int) -> int:
    """How long before the new tick an arrival lands that came ahead_ns before the old one."""
    return (ahead_ns + (sched_after - sched_before)) % PERIOD_NS


def test_arrivals_just_before_the_ticks_move_the_ticks_away_from_them():
    keeper, sched = PhaseKeeper(PERIOD_NS), PeriodicSchedule(1000.0, start_ns=0)
    before = sched.next_deadline_ns
    assert _window(keeper, sched, 10**9, late_every=2, arrivals_ahead_ns=[20_000])
    ahead = _ahead_after(before, sched.next_deadline_ns, 20_000)
    assert ahead >= GUARD_BINS * PERIOD_NS // BINS  # outside the guard before the new tick


def test_a_single_clients_arrivals_end_up_in_the_middle_of_the_period_between_two_ticks():
    keeper, sched = PhaseKeeper(PERIOD_NS), PeriodicSchedule(1000.0, start_ns=0)
    before = sched.next_deadline_ns
    assert _window(keeper, sched, 10**9, late_every=2, arrivals_ahead_ns=[20_000])
    ahead = _ahead_after(before, sched.next_deadline_ns, 20_000)
    guard_ns = GUARD_BINS * PERIOD_NS // BINS
    assert guard_ns <= ahead <= PERIOD_NS - guard_ns  # clear of the tick before and after
    assert abs(ahead - PERIOD_NS / 2) <= PERIOD_NS // BINS  # about half a period from both


def test_several_clients_put_the_ticks_in_the_largest_gap_between_them():
    keeper, sched = PhaseKeeper(PERIOD_NS), PeriodicSchedule(1000.0, start_ns=0)
    clients = [10_000, 260_000, 330_000, 410_000, 700_000]  # the largest gap: 410..700 us
    before = sched.next_deadline_ns
    assert _window(keeper, sched, 10**9, late_every=3, arrivals_ahead_ns=clients)
    guard_ns = GUARD_BINS * PERIOD_NS // BINS
    for ahead in clients:
        assert _ahead_after(before, sched.next_deadline_ns, ahead) >= guard_ns


def test_ticks_on_time_or_rarely_late_stay_where_they_are():
    keeper, sched = PhaseKeeper(PERIOD_NS), PeriodicSchedule(1000.0, start_ns=0)
    assert not _window(keeper, sched, 10**9, late_every=0, arrivals_ahead_ns=[20_000])
    assert not _window(keeper, sched, 2 * 10**9, late_every=WINDOW_TICKS, arrivals_ahead_ns=[20_000])
    assert sched.phase_shifts == 0


def test_the_phase_moves_at_most_once_a_second():
    keeper, sched = PhaseKeeper(PERIOD_NS), PeriodicSchedule(1000.0, start_ns=0)
    assert _window(keeper, sched, 10**9, late_every=2, arrivals_ahead_ns=[20_000])
    assert not _window(keeper, sched, 10**9 + 5, late_every=2, arrivals_ahead_ns=[20_000])
    assert _window(keeper, sched, 2 * 10**9 + 10, late_every=2, arrivals_ahead_ns=[20_000])
    assert sched.phase_shifts == 2


def test_arrivals_spread_over_the_whole_period_do_not_move_the_ticks():
    rng = random.Random(3)
    keeper, sched = PhaseKeeper(PERIOD_NS), PeriodicSchedule(1000.0, start_ns=0)
    spread = [rng.randrange(PERIOD_NS) for _ in range(40)]
    assert not _window(keeper, sched, 10**9, late_every=2, arrivals_ahead_ns=spread)


def test_every_shift_is_inside_one_period():
    rng = random.Random(5)
    for _ in range(200):
        keeper = PhaseKeeper(PERIOD_NS)
        keeper.arrivals = [rng.randrange(5) for _ in range(BINS)]
        assert 0 <= keeper.best_shift_ns() < PERIOD_NS
