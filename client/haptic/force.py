"""Force feedback: a virtual spring from the commanded tip position to the one the robot reached.

Where the robot follows, the two coincide and the force is zero; where the target is out of
reach or beyond the bending limits, the hand feels a pull back towards the reachable tip, which
makes the workspace boundary tangible. Safety:

* the force is saturated at ``max_force_n``;
* an answer is judged by the age of its target (now minus the target's send time, both on this
  client's clock), never by when it arrived: an answer to a target older than `stale_after_s`
  renders no force, nor does any answer while the server is gone;
* only answers whose configuration the robot holds for that target render (RENDERED_STATUSES);
* after any gap (a tick without a fresh answer: start, stall, server gone, stale answers) the
  force ramps back in (ForceRamp): its scale rises from 0 to 1 over ``ramp_in_s`` (250 ms by
  default, at most two ticks' worth per tick), so a resumed stream never steps the force up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pdqik.client.errors import ClientOptionsError
from pdqik.proto.status import WireStatus

ZERO_N = (0.0, 0.0, 0.0)
#: Time for the force's scale to rise from 0 to 1 after a gap, by default, s.
DEFAULT_RAMP_IN_S = 0.25
#: Statuses whose configuration is the robot's answer to that very target: they render a force.
#: NOT_CONVERGED, SEARCHING, EXPIRED, UNSPECIFIED and every unknown value do not.
RENDERED_STATUSES = frozenset(
    {
        WireStatus.OK,
        WireStatus.AT_BOUND,
        WireStatus.UNREACHABLE,
        WireStatus.DEADLINE_MISSED,
        WireStatus.LIMITED,
    }
)


@dataclass(frozen=True, slots=True)
class SpringLaw:
    """Spring parameters.

    Attributes:
        stiffness_n_per_mm: Spring constant, N/mm.
        max_force_n: Saturation of the force magnitude, N.
        stale_after_s: An answer to a target older than this renders no force, s.
        ramp_in_s: After a gap the force's scale rises from 0 to 1 over this long, s.
    """

    stiffness_n_per_mm: float = 0.2
    max_force_n: float = 3.0
    stale_after_s: float = 0.05
    ramp_in_s: float = DEFAULT_RAMP_IN_S

    def __post_init__(self) -> None:
        for name, value in (
            ("stiffness_n_per_mm", self.stiffness_n_per_mm),
            ("max_force_n", self.max_force_n),
            ("stale_after_s", self.stale_after_s),
            ("ramp_in_s", self.ramp_in_s),
        ):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise ClientOptionsError(f"{name} = {value!r}, allowed a finite number >= 0")

    def force_n(
        self,
        commanded_mm: tuple[float, float, float],
        reached_mm: tuple[float, float, float],
        target_age_s: float,
        server_present: bool = True,
    ) -> tuple[float, float, float]:
        """The force on the hand, N, base frame: k (reached - commanded), saturated; zero when stale.

        Args:
            commanded_mm: The tip position the device commands, mm.
            reached_mm: The tip position of the answer, mm.
            target_age_s: Age of the answer's target (now minus its send time), s.
            server_present: False when the server's liveliness token is gone.
        """
        if not server_present or not target_age_s <= self.stale_after_s:
            return ZERO_N
        k = self.stiffness_n_per_mm
        f = [k * (r - c) for r, c in zip(reached_mm, commanded_mm, strict=False)]
        norm = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
        if norm > self.max_force_n:
            scale = self.max_force_n / norm
            f = [v * scale for v in f]
        return (f[0], f[1], f[2])


class ForceRamp:
    """The scale of the rendered force: 0 after any gap, then rising to 1 over ``ramp_in_s``.

    Args:
        ramp_in_s: Time from 0 to 1, s (0: no ramp).
        period_s: The loop's tick period, s: one tick raises the scale by at most two periods'
            worth, so that a late tick (the client's own stall) does not step it up either.
    """

    def __init__(self, ramp_in_s: float, period_s: float) -> None:
        self.ramp_in_s = ramp_in_s
        self._max_step_s = 2.0 * period_s
        self.scale = 0.0
        self._last_ns: int | None = None

    def step(self, fresh: bool, now_ns: int) -> float:
        """The scale for this tick: 0 (and the ramp restarts) unless ``fresh``."""
        if not fresh:
            self.scale, self._last_ns = 0.0, None
            return 0.0
        if self.ramp_in_s <= 0.0:
            self.scale = 1.0
        elif self._last_ns is not None:
            dt_s = min((now_ns - self._last_ns) / 1e9, self._max_step_s)
            self.scale = min(1.0, self.scale + dt_s / self.ramp_in_s)
        self._last_ns = now_ns
        return self.scale


class StallGuard:
    """After the answers stall, the force may fall at once but rises back only gradually.

    A stall: no new rendered answer for ``stall_ticks`` ticks while the last one is still fresh
    (a server pause shorter than the stale limit, which the spring keeps rendering). The robot
    did not move meanwhile; the answers after it show the lag while the robot catches up at its
    motion limits. So that the lag never steps the force up, from the stall on the part of the
    force above the level it had when the stall began is scaled by a ramp from 0 to 1 over
    ``ramp_in_s`` (ForceRamp); the guard ends when the ramp is full.

    Args:
        stall_ticks: Ticks without a new answer that make a stall.
        ramp_in_s: The ramp's time from 0 to 1, s (0: no guard).
        period_s: The loop's tick period, s.
    """

    def __init__(self, stall_ticks: int, ramp_in_s: float, period_s: float) -> None:
        self.stall_ticks = stall_ticks
        self.ramp = ForceRamp(ramp_in_s, period_s)
        self.active = False
        self.level_n = 0.0  # the force's magnitude when the stall began, N
        self.stalls = 0  # stalls seen (each starts a guard), for the summary
        self._quiet = 0  # ticks since the last new answer

    def apply(
        self, force: tuple[float, float, float], new_answer: bool, now_ns: int
    ) -> tuple[float, float, float]:
        """The force to render this tick; ``new_answer``: the rendered answer is new this tick."""
        self._quiet = 0 if new_answer else self._quiet + 1
        norm = math.sqrt(force[0] ** 2 + force[1] ** 2 + force[2] ** 2)
        if self._quiet >= self.stall_ticks and self.ramp.ramp_in_s > 0.0:
            if not self.active:
                self.active, self.level_n = True, norm
                self.stalls += 1
            self.ramp.step(False, now_ns)  # the ramp starts when the answers resume
            return force if norm <= self.level_n else _scaled(force, self.level_n / norm)
        if not self.active:
            return force
        scale = self.ramp.step(True, now_ns)
        if scale >= 1.0:
            self.active = False
        if norm <= self.level_n:
            return force
        allowed = self.level_n + scale * (norm - self.level_n)
        return _scaled(force, allowed / norm)


def _scaled(f: tuple[float, float, float], k: float) -> tuple[float, float, float]:
    return (k * f[0], k * f[1], k * f[2])
