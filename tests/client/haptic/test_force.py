"""The virtual-spring force law."""

from __future__ import annotations

import itertools
import math

import pytest

from pdqik.client.errors import ClientOptionsError
from pdqik.client.haptic.force import ZERO_N, ForceRamp, SpringLaw, StallGuard


def test_no_force_where_the_robot_reached_the_command():
    assert SpringLaw().force_n((1.0, 2.0, 150.0), (1.0, 2.0, 150.0), 0.001) == (0.0, 0.0, 0.0)


def test_force_pulls_the_hand_towards_the_reached_tip():
    law = SpringLaw(stiffness_n_per_mm=0.5, max_force_n=100.0)
    f = law.force_n(commanded_mm=(10.0, 0.0, 150.0), reached_mm=(8.0, 1.0, 150.0), target_age_s=0.0)
    assert f == pytest.approx((-1.0, 0.5, 0.0))


def test_force_saturates_at_its_limit_keeping_the_direction():
    law = SpringLaw(stiffness_n_per_mm=1.0, max_force_n=2.0)
    f = law.force_n((0.0, 0.0, 0.0), (30.0, 40.0, 0.0), 0.0)
    assert math.hypot(*f) == pytest.approx(2.0)
    assert f[0] / f[1] == pytest.approx(30.0 / 40.0)


def test_force_goes_to_zero_when_the_solution_is_stale_or_the_server_is_gone():
    law = SpringLaw(stale_after_s=0.05)
    assert law.force_n((0.0, 0.0, 0.0), (5.0, 0.0, 0.0), 0.051) == ZERO_N
    assert law.force_n((0.0, 0.0, 0.0), (5.0, 0.0, 0.0), math.nan) == ZERO_N
    assert law.force_n((0.0, 0.0, 0.0), (5.0, 0.0, 0.0), 0.0, server_present=False) == ZERO_N
    assert law.force_n((0.0, 0.0, 0.0), (5.0, 0.0, 0.0), 0.049) != ZERO_N


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"stiffness_n_per_mm": -1.0}, r"stiffness_n_per_mm = -1\.0"),
        ({"max_force_n": math.inf}, r"max_force_n = inf"),
        ({"stale_after_s": "soon"}, r"stale_after_s = 'soon'"),
    ],
)
def test_bad_spring_parameters_are_named_errors(kwargs, match):
    with pytest.raises(ClientOptionsError, match=match):
        SpringLaw(**kwargs)


def test_the_ramp_starts_at_zero_and_reaches_full_scale_after_its_time():
    ramp = ForceRamp(ramp_in_s=0.25, period_s=0.001)
    scales = [ramp.step(True, k * 1_000_000) for k in range(300)]
    assert scales[0] == 0.0
    assert all(b - a <= 0.004 + 1e-12 for a, b in itertools.pairwise(scales))
    assert scales[249] == pytest.approx(0.996) and scales[251] == 1.0


def test_any_gap_restarts_the_ramp_from_zero():
    ramp = ForceRamp(ramp_in_s=0.25, period_s=0.001)
    for k in range(400):
        ramp.step(True, k * 1_000_000)
    assert ramp.step(False, 400_000_000) == 0.0
    assert ramp.step(True, 401_000_000) == 0.0


def test_a_late_tick_of_the_client_itself_raises_the_scale_by_two_periods_only():
    ramp = ForceRamp(ramp_in_s=0.25, period_s=0.001)
    ramp.step(True, 0)
    assert ramp.step(True, 2_000_000_000) == pytest.approx(0.008)  # 2 s late: still two ticks' worth


def test_unfinished_and_unset_statuses_render_no_force():
    from pdqik.client.haptic.force import RENDERED_STATUSES
    from pdqik.proto.status import WireStatus

    for status in (
        WireStatus.UNSPECIFIED,
        WireStatus.EXPIRED,
        WireStatus.NOT_CONVERGED,
        WireStatus.SEARCHING,
    ):
        assert status not in RENDERED_STATUSES
    assert WireStatus.OK in RENDERED_STATUSES and WireStatus.UNREACHABLE in RENDERED_STATUSES


def _tick_ns(k: int) -> int:
    return 1_000_000 * k  # 1 kHz


def test_after_a_stall_the_force_rises_back_only_along_the_ramp():
    guard = StallGuard(stall_ticks=3, ramp_in_s=0.25, period_s=0.001)
    small, large = (0.0, 0.0, 0.01), (0.0, 0.0, 0.06)
    k = 0
    for k in range(10):  # answers every tick: untouched
        assert guard.apply(small, True, _tick_ns(k)) == small
    for k in range(10, 25):  # the answers stall: the last one keeps rendering
        assert guard.apply(small, False, _tick_ns(k)) == small
    assert guard.active and guard.stalls == 1 and guard.level_n == pytest.approx(0.01)
    # answers resume with the robot's lag: the excess over the level ramps in from 0
    first = guard.apply(large, True, _tick_ns(25))
    assert first[2] == pytest.approx(0.01, abs=1e-12)
    rendered = [guard.apply(large, True, _tick_ns(k))[2] for k in range(26, 300)]
    assert all(b >= a - 1e-15 for a, b in itertools.pairwise(rendered))  # rising, never stepping
    assert rendered[9] == pytest.approx(0.01 + 0.05 * 10 * 0.001 / 0.25)
    assert rendered[-1] == pytest.approx(0.06) and not guard.active


def test_after_a_stall_a_smaller_force_is_rendered_at_once():
    guard = StallGuard(stall_ticks=3, ramp_in_s=0.25, period_s=0.001)
    for k in range(5):
        guard.apply((0.0, 0.0, 1.0), k == 0, _tick_ns(k))
    assert guard.apply((0.0, 0.0, 0.2), True, _tick_ns(5)) == (0.0, 0.0, 0.2)


def test_answers_every_tick_never_start_the_guard():
    guard = StallGuard(stall_ticks=3, ramp_in_s=0.25, period_s=0.001)
    for k in range(100):
        guard.apply((0.0, 0.0, 0.1 * (k % 7)), k % 3 != 2, _tick_ns(k))  # one tick in three quiet
    assert guard.stalls == 0 and not guard.active
