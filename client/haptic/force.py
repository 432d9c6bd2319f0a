"""The force law and its guards.

* SpringLaw: the link's spring, from the tip a target commanded to the tip the robot reached
  for it (the robot's shortfall for that target, never the hand's motion since), saturated.
* ForceRamp: after any gap (no fresh answer, a clutch, homing) the force's scale rises from 0
  to 1 over ``ramp_in_s``.
* ForceSlew: no step. Per tick the force's magnitude may rise by at most what the hand's own
  motion explains (the stiffest fixture's stiffness times the command's displacement this
  tick) plus the ramp's rate (max force / ramp time, per tick); it may fall at once. So a
  delay, a resume, a clutch, a moved wall or someone else's answer never steps it up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pdqik.client.haptic.checks import check_range
from pdqik.client.haptic.rotation import ZERO3, Vec3, clipped, norm, scale, sub
from pdqik.proto.status import WireStatus

ZERO_N = ZERO3
#: Time for the force's scale to rise from 0 to 1 after a gap, by default, s.
DEFAULT_RAMP_IN_S = 0.25
#: Statuses whose configuration is the robot's answer to that very target (on its way there,
#: or the best effort it holds): they render a force. SEARCHING (the robot holds elsewhere),
#: EXPIRED (not solved), UNSPECIFIED and every unknown value do not.
RENDERED_STATUSES = frozenset(
    {
        WireStatus.OK,
        WireStatus.AT_BOUND,
        WireStatus.UNREACHABLE,
        WireStatus.NOT_CONVERGED,
        WireStatus.DEADLINE_MISSED,
        WireStatus.LIMITED,
    }
)


@dataclass(frozen=True, slots=True)
class SpringLaw:
    """The link's spring and the force limits.

    Attributes:
        stiffness_n_per_mm: Spring constant, N per mm of the robot's shortfall.
        max_force_n: Saturation of the force magnitude, N.
        ramp_in_s: After a gap the force's scale rises from 0 to 1 over this long, s.
    """

    stiffness_n_per_mm: float = 0.2
    max_force_n: float = 3.0
    ramp_in_s: float = DEFAULT_RAMP_IN_S

    def __post_init__(self) -> None:
        check_range("stiffness_n_per_mm", self.stiffness_n_per_mm, 0.0, 100.0, "N/mm")
        check_range("max_force_n", self.max_force_n, 0.0, 100.0, "N")
        check_range("ramp_in_s", self.ramp_in_s, 0.0, 10.0, "s")

    def force_n(self, commanded_mm: Vec3, reached_mm: Vec3) -> Vec3:
        """k (reached - commanded), saturated at max_force_n, N (base frame)."""
        return clipped(scale(sub(reached_mm, commanded_mm), self.stiffness_n_per_mm), self.max_force_n)

    def rise_per_tick_n(self, period_s: float) -> float:
        """The ramp's rate: full scale over ramp_in_s, per tick of period_s, N (no ramp: inf)."""
        return math.inf if self.ramp_in_s <= 0.0 else self.max_force_n * period_s / self.ramp_in_s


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


class ForceSlew:
    """No step: the force's magnitude rises per tick by at most
    ``stiffness_n_per_mm * |command step| + rise_per_tick_n``; it falls at once.

    Args:
        stiffness_n_per_mm: The stiffest thing the hand can press into (spring, wall), N/mm.
        rise_per_tick_n: What may rise per tick beyond the hand's own motion, N.

    Attributes:
        level_n: The magnitude rendered at the last tick, N.
        limited_ticks: Ticks at which the guard held the force back.
    """

    def __init__(self, stiffness_n_per_mm: float, rise_per_tick_n: float) -> None:
        self.stiffness_n_per_mm, self.rise_per_tick_n = stiffness_n_per_mm, rise_per_tick_n
        self.level_n = 0.0
        self.limited_ticks = 0

    def allowed_n(self, command_step_mm: float) -> float:
        """The largest magnitude this tick may render, N."""
        return self.level_n + self.stiffness_n_per_mm * command_step_mm + self.rise_per_tick_n

    def apply(self, force: Vec3, command_step_mm: float) -> Vec3:
        """The force to render this tick (the direction kept, the magnitude bounded)."""
        allowed = self.allowed_n(command_step_mm)
        magnitude = norm(force)
        if magnitude > allowed:
            self.limited_ticks += 1
            force, magnitude = scale(force, allowed / magnitude), allowed
        self.level_n = magnitude
        return force

    def reset(self) -> None:
        """The force was cut (a clutch, a gap): the next rise starts from 0."""
        self.level_n = 0.0
