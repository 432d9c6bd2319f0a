"""Which answers are fresh enough to render: a staleness limit fitted to the link.

Each new answer's round trip (from its target's production to the answer's arrival, on the
loop's clock) goes into a window of the last ``window`` answers; the limit is

    clamp(p50 + jitter_factor * (p99 - p50) + margin,  min,  max)

so a link of 50 ms with 1 ms of jitter renders its answers (limit ~62 ms) and the force is
cut only when the answers stop coming (the newest one ages past the limit), not because the
link is long. Bounds keep it sane: never below ``min_ms`` (loopback), never above ``max_ms``
(a force half a second old is not worth feeling). ``fixed_ms`` sets a fixed limit instead.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from pdqik.client.haptic.checks import check_range

#: Answers between two refits of the limit.
REFIT_EVERY = 50


@dataclass(frozen=True)
class FreshnessSettings:
    """The staleness limit.

    Attributes:
        fixed_ms: A fixed limit, ms (None: fitted to the measured round trip).
        min_ms: The fitted limit's floor, ms.
        max_ms: Its ceiling, ms.
        margin_ms: Added to the fitted limit, ms.
        jitter_factor: How many jitters (p99 - p50) above the median the limit lies.
        window: Answers the fit looks back over.
    """

    fixed_ms: float | None = None
    min_ms: float = 20.0
    max_ms: float = 500.0
    margin_ms: float = 10.0
    jitter_factor: float = 2.0
    window: int = 1000

    def __post_init__(self) -> None:
        if self.fixed_ms is not None:
            check_range("stale_ms", self.fixed_ms, 0.1, 10_000.0, "ms", "or 'auto' to fit it to the link")
        check_range("stale_min_ms", self.min_ms, 0.1, 10_000.0, "ms")
        check_range("stale_max_ms", self.max_ms, self.min_ms, 10_000.0, "ms", "at least stale_min_ms")
        check_range("margin_ms", self.margin_ms, 0.0, 1000.0, "ms")
        check_range("jitter_factor", self.jitter_factor, 0.0, 100.0, "")
        check_range("window", self.window, 10, 1_000_000, "answers")


class FreshnessLimit:
    """The staleness limit, refitted as answers arrive.

    Attributes:
        limit_s: The current limit, s.
        p50_s, jitter_s: The last fit's median round trip and jitter (p99 - p50), s.
    """

    def __init__(self, settings: FreshnessSettings) -> None:
        self.settings = settings
        self._window: deque[float] = deque(maxlen=settings.window)
        self._since_fit = 0
        self.p50_s = self.jitter_s = math.nan
        fixed = settings.fixed_ms
        self.limit_s = (fixed if fixed is not None else settings.max_ms) / 1e3

    @property
    def fitted(self) -> bool:
        """True when the limit follows the link."""
        return self.settings.fixed_ms is None

    def add(self, round_trip_s: float) -> None:
        """One new answer's round trip, s."""
        self._window.append(round_trip_s)
        self._since_fit += 1
        if len(self._window) == 1 or self._since_fit >= REFIT_EVERY:
            self._fit()

    def _fit(self) -> None:
        self._since_fit = 0
        p50, p99 = np.percentile(np.fromiter(self._window, float), [50.0, 99.0])
        self.p50_s, self.jitter_s = float(p50), float(p99 - p50)
        if not self.fitted:
            return
        s = self.settings
        limit_ms = 1e3 * (self.p50_s + s.jitter_factor * self.jitter_s) + s.margin_ms
        self.limit_s = min(max(limit_ms, s.min_ms), s.max_ms) / 1e3

    def fresh(self, age_s: float) -> bool:
        """True when an answer whose target is ``age_s`` old may render."""
        return age_s <= self.limit_s

    def describe(self) -> str:
        """For the live line: the limit and where it comes from."""
        if not self.fitted:
            return f"stale > {self.limit_s * 1e3:.0f} ms (fixed)"
        if math.isnan(self.p50_s):
            return f"stale > {self.limit_s * 1e3:.0f} ms (no answer yet)"
        return (
            f"stale > {self.limit_s * 1e3:.0f} ms (rt {self.p50_s * 1e3:.1f} ms, "
            f"jitter {self.jitter_s * 1e3:.1f} ms)"
        )
