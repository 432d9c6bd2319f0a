"""The staleness limit fitted to the link."""

from __future__ import annotations

import random

import pytest

from pdqik.client.errors import ClientOptionsError
from pdqik.client.haptic.freshness import FreshnessLimit, FreshnessSettings


def test_a_long_link_renders_its_answers_and_the_limit_says_where_it_comes_from():
    rng = random.Random(26)
    fit = FreshnessLimit(FreshnessSettings())
    for _ in range(500):
        fit.add(0.050 + rng.uniform(0.0, 0.002))  # 50 ms, 2 ms of jitter
    assert 0.055 < fit.limit_s < 0.070
    assert fit.fresh(0.052) and not fit.fresh(0.080)
    assert fit.describe().startswith("stale > 6") and "rt 51.0 ms" in fit.describe()


def test_the_fitted_limit_stays_within_its_bounds():
    low = FreshnessLimit(FreshnessSettings(min_ms=20.0, max_ms=500.0))
    for _ in range(100):
        low.add(0.0002)  # loopback
    assert low.limit_s == pytest.approx(0.020)
    high = FreshnessLimit(FreshnessSettings(min_ms=20.0, max_ms=500.0))
    for _ in range(100):
        high.add(2.0)  # a link of 2 s: not worth feeling
    assert high.limit_s == pytest.approx(0.5)


def test_a_fixed_limit_is_kept_whatever_the_link():
    fixed = FreshnessLimit(FreshnessSettings(fixed_ms=50.0))
    for _ in range(100):
        fixed.add(0.2)
    assert fixed.limit_s == pytest.approx(0.05) and "fixed" in fixed.describe()


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"fixed_ms": -1.0}, r"stale_ms = -1.0, allowed 0.1 to 10000 ms; or 'auto'"),
        ({"min_ms": 100.0, "max_ms": 50.0}, r"stale_max_ms = 50.0, allowed 100 to 10000 ms"),
    ],
)
def test_bad_freshness_settings_are_named_errors(kwargs, match):
    with pytest.raises(ClientOptionsError, match=match):
        FreshnessSettings(**kwargs)
