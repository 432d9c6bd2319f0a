"""The virtual-spring force law."""

from __future__ import annotations

import math

import pytest

from pdqik.client.errors import ClientOptionsError
from pdqik.client.haptic.force import ZERO_N, SpringLaw


def test_no_force_where_the_robot_reached_the_command():
    assert SpringLaw().force_n((1.0, 2.0, 150.0), (1.0, 2.0, 150.0), 0.001) == (0.0, 0.0, 0.0)


def test_force_pulls_the_hand_towards_the_reached_tip():
    law = SpringLaw(stiffness_n_per_mm=0.5, max_force_n=100.0)
    f = law.force_n(commanded_mm=(10.0, 0.0, 150.0), reached_mm=(8.0, 1.0, 150.0), solution_age_s=0.0)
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
