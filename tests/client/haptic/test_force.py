"""The link's spring, the ramp after a gap and the no-step guard."""

from __future__ import annotations

import itertools
import math
import random

import pytest

from pdqik.client.errors import ClientOptionsError
from pdqik.client.haptic.force import RENDERED_STATUSES, ForceRamp, ForceSlew, SpringLaw
from pdqik.client.haptic.rotation import norm
from pdqik.proto.status import WireStatus


def test_no_force_where_the_robot_reached_the_command():
    assert SpringLaw().force_n((1.0, 2.0, 150.0), (1.0, 2.0, 150.0)) == (0.0, 0.0, 0.0)


def test_force_pulls_the_hand_towards_the_reached_tip():
    law = SpringLaw(stiffness_n_per_mm=0.5, max_force_n=100.0)
    assert law.force_n((10.0, 0.0, 150.0), (8.0, 1.0, 150.0)) == pytest.approx((-1.0, 0.5, 0.0))


def test_force_saturates_at_its_limit_keeping_the_direction():
    f = SpringLaw(stiffness_n_per_mm=1.0, max_force_n=2.0).force_n((0.0, 0.0, 0.0), (30.0, 40.0, 0.0))
    assert math.hypot(*f) == pytest.approx(2.0)
    assert f[0] / f[1] == pytest.approx(30.0 / 40.0)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"stiffness_n_per_mm": -1.0}, r"stiffness_n_per_mm = -1\.0, allowed 0 to 100 N/mm"),
        ({"max_force_n": math.inf}, r"max_force_n = inf"),
        ({"ramp_in_s": "soon"}, r"ramp_in_s = 'soon'"),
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


def test_what_renders_is_an_answer_whose_configuration_the_robot_holds_for_its_target():
    for status in (WireStatus.UNSPECIFIED, WireStatus.EXPIRED, WireStatus.SEARCHING):
        assert status not in RENDERED_STATUSES
    for status in (WireStatus.OK, WireStatus.LIMITED, WireStatus.UNREACHABLE, WireStatus.NOT_CONVERGED):
        assert status in RENDERED_STATUSES  # NOT_CONVERGED: the best effort the robot holds


def test_the_slew_lets_a_force_fall_at_once_and_rise_only_as_the_hand_moves_or_the_ramp_allows():
    slew = ForceSlew(stiffness_n_per_mm=0.5, rise_per_tick_n=0.012)
    assert slew.apply((0.0, 0.0, 3.0), 0.0) == pytest.approx((0.0, 0.0, 0.012))  # a step held back
    assert slew.apply((0.0, 0.0, 3.0), 2.0) == pytest.approx((0.0, 0.0, 0.012 + 1.0 + 0.012))
    assert slew.apply((0.0, 0.0, 0.1), 0.0) == (0.0, 0.0, 0.1)  # falls at once
    assert slew.limited_ticks == 2


def test_seeded_random_forces_never_rise_by_more_than_the_bound():
    rng = random.Random(22)
    slew = ForceSlew(stiffness_n_per_mm=0.5, rise_per_tick_n=0.012)
    last = 0.0
    for _ in range(5000):
        wanted = tuple(rng.uniform(-3.0, 3.0) * (rng.random() < 0.7) for _ in range(3))
        step = rng.choice([0.0, 0.01, rng.uniform(0.0, 1.0)])
        out = norm(slew.apply(wanted, step))  # type: ignore[arg-type]
        assert out - last <= 0.5 * step + 0.012 + 1e-12
        assert out <= norm(wanted) + 1e-12  # never more than asked
        last = out
