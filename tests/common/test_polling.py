"""wait_for: a poll bounded in time and in count."""

from __future__ import annotations

import math
import threading

import pytest

from pdqik.common.errors import PollError
from pdqik.common.polling import wait_for


def test_returns_the_first_truthy_value_of_the_probe():
    values = iter([None, 0, "", "ready", "later"])
    assert wait_for(lambda: next(values), timeout_s=5.0, interval_s=0.001) == "ready"


def test_gives_up_after_the_count_even_when_time_is_left():
    calls = []
    assert wait_for(lambda: calls.append(1), timeout_s=60.0, interval_s=0.001, attempts=7) is None
    assert len(calls) == 7


def test_a_zero_timeout_asks_once():
    calls = []
    assert wait_for(lambda: calls.append(1), timeout_s=0.0) is None
    assert len(calls) == 1


def test_sees_what_another_thread_sets():
    ready = threading.Event()
    timer = threading.Timer(0.05, ready.set)
    timer.start()
    try:
        assert wait_for(ready.is_set, timeout_s=30.0, interval_s=0.001) is True
    finally:
        timer.cancel()


@pytest.mark.parametrize("timeout_s", [-1.0, math.inf, math.nan])
def test_a_timeout_that_is_not_finite_and_non_negative_is_refused(timeout_s):
    with pytest.raises(PollError, match=r"timeout_s .* must be finite and >= 0 s"):
        wait_for(lambda: True, timeout_s)


@pytest.mark.parametrize("interval_s", [0.0, -0.1, math.nan])
def test_an_interval_that_is_not_positive_is_refused(interval_s):
    with pytest.raises(PollError, match=r"interval_s .* must be finite and > 0 s"):
        wait_for(lambda: True, 1.0, interval_s)
