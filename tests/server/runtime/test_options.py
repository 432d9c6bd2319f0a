"""Server settings: defaults, derived ns values, and refusals that name the value and the range."""

from __future__ import annotations

import pytest

from pdqik.server.core.errors import ServerError
from pdqik.server.runtime.errors import ServerOptionsError
from pdqik.server.runtime.options import ServerOptions


def test_defaults_are_1_khz_with_a_one_period_budget():
    o = ServerOptions()
    assert (o.rate_hz, o.period_ns, o.deadline_ns) == (1000.0, 1_000_000, 1_000_000)
    assert (o.stale_ns, o.status_period_ns, o.spin_ns) == (100_000_000, 100_000_000, 300_000)


def test_an_explicit_budget_is_used():
    assert ServerOptions(rate_hz=500.0, deadline_us=250.0).deadline_ns == 250_000


@pytest.mark.parametrize(
    "kwargs",
    [
        {"rate_hz": 0},
        {"rate_hz": float("nan")},
        {"deadline_us": -1.0},
        {"stale_ms": 0},
        {"status_hz": 2000.0},
        {"spin_us": -5},
        {"channel_capacity": 0},
        {"channel_capacity": 2.5},
        {"warmup_solves": -1},
        {"busy_hold_s": True},
        {"log_every_s": -1},
    ],
)
def test_out_of_range_settings_are_refused_naming_the_value_and_the_range(kwargs):
    with pytest.raises(ServerOptionsError) as info:
        ServerOptions(**kwargs)
    name, value = next(iter(kwargs.items()))
    assert str(info.value).startswith(f"{name} = {value!r}; allowed ")
    assert isinstance(info.value, ServerError)


def test_a_bad_prefix_is_refused():
    with pytest.raises(ServerOptionsError, match="key prefix"):
        ServerOptions(prefix="pdq/*")
