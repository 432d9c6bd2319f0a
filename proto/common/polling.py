"""A bounded poll: wait for a condition that another thread or process makes true.

Every wait in our programs and tests is bounded twice, in time and in count, so that neither a
clock that stands still nor a probe that returns at once can make it spin for ever:

    line = wait_for(lambda: READY in log_text(), timeout_s=30.0, interval_s=0.01)
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TypeVar

from pdqik.common.errors import PollError

T = TypeVar("T")


def wait_for(
    probe: Callable[[], T], timeout_s: float, interval_s: float = 0.002, attempts: int | None = None
) -> T | None:
    """Calls ``probe`` until it returns something truthy and returns that value.

    Args:
        probe: What to ask; called at least once, and once more at the deadline.
        timeout_s: How long to wait at most, s (0: ask once).
        interval_s: The sleep between two calls, s.
        attempts: The most calls (default: as many as ``timeout_s / interval_s``, plus two).

    Returns:
        The first truthy value, or None when the time or the count ran out.

    Raises:
        PollError: a negative or non-finite timeout, or an interval that is not positive.
    """
    if not (math.isfinite(timeout_s) and timeout_s >= 0.0):
        raise PollError(f"timeout_s {timeout_s!r} must be finite and >= 0 s")
    if not (math.isfinite(interval_s) and interval_s > 0.0):
        raise PollError(f"interval_s {interval_s!r} must be finite and > 0 s")
    count = attempts if attempts is not None else math.ceil(timeout_s / interval_s) + 2
    deadline = time.monotonic() + timeout_s
    for _ in range(max(1, count)):
        value = probe()
        if value:
            return value
        if time.monotonic() >= deadline:
            return None
        time.sleep(interval_s)
    return None
