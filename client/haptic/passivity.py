"""A time-domain passivity observer and controller on the device's port (Ryu and Hannaford;
as in sai2-primitives' POPCBilateralTeleoperation, here on the one port the hand touches).

The observer integrates the energy the operator has put into the teleoperator (device, link,
server, robot and fixtures seen as one system) through the handle, in device units (N, m):

    E_k = E_{k-1} - F_{k-1} . (x_k - x_{k-1})      J

the exact work of the force held over the last tick against the handle's displacement. A
passive teleoperator never gives back more than it was given: E >= 0. A delayed link can make
it do so (a wall discovered late holds energy the hand never put in; a delayed spring pulls
after the robot has caught up). Before it renders a force the controller predicts the next
tick's work, w = -F . dx (the handle keeping its velocity), and keeps E + w above a reserve: a
floor (``reserve_j``, so that a prediction's error never takes E below 0) plus the error's
estimate (|F| times the last change of dx). Where it would fall short it

1. adds a damping force -alpha v, alpha = deficit / (|v|^2 dt) up to the maximum damping (|v|
   floored so that a slow hand can still be damped), which only ever opposes the handle's
   velocity; and where that is not enough (a capped damper on a slow hand)
2. takes away the part of the force along the handle's motion that would do the work; and
3. scales the force down so that even the worst next tick (the handle's displacement off the
   prediction by twice the last change of it, plus 1 um) cannot take E below 0.

All three only remove energy (the force only falls; it never rises). The observer restarts at
every engage (homing and the detached hand are not teleoperation). It does not forget: energy
the hand put in long ago (dissipated by the robot's lag, say) lets the teleoperator give that
much back later, which is passive and which this controller therefore allows.
"""

from __future__ import annotations

from dataclasses import dataclass

from pdqik.client.haptic.checks import check_range
from pdqik.client.haptic.force import ForceSlew
from pdqik.client.haptic.rotation import ZERO3, Vec3, add, clipped, dot, norm, scale, sub

#: The error assumed for the next tick's predicted displacement: this many times the last
#: change of the displacement (the hand's acceleration may change), plus the floor, m.
PREDICTION_ERROR_FACTOR = 2.0
PREDICTION_FLOOR_M = 1e-6


@dataclass(frozen=True)
class PassivitySettings:
    """The passivity controller.

    Attributes:
        enabled: The controller acts (the observer always observes).
        max_damping_n_s_per_m: The most damping it adds, N s/m (the device's own limit, when
            lower, wins).
        min_speed_m_s: The floor on |v| in the damping gain, m/s.
        reserve_j: The energy the controller keeps in the port, J (at each engage the first
            force that would push the hand waits until the hand has put this much in).
    """

    enabled: bool = True
    max_damping_n_s_per_m: float = 20.0
    min_speed_m_s: float = 0.01
    reserve_j: float = 2e-5

    def __post_init__(self) -> None:
        check_range("max_damping_n_s_per_m", self.max_damping_n_s_per_m, 0.0, 1e4, "N s/m")
        check_range("min_speed_m_s", self.min_speed_m_s, 1e-6, 10.0, "m/s")
        check_range("reserve_j", self.reserve_j, 0.0, 1.0, "J")


class PassivityController:
    """Observer and controller of the device port.

    Args:
        settings: The controller's settings.
        device_max_damping_n_s_per_m: The device's own limit (0: take the settings').

    Attributes:
        energy_j: The observed energy put in by the operator since the engage, J.
        min_energy_j: Its least value over the run, J.
        dissipated_j: Energy the controller took out (predicted), J.
        active_ticks: Ticks at which it added damping.
        last_damping_n: The damping force of the last tick, N (device frame).
    """

    def __init__(self, settings: PassivitySettings, device_max_damping_n_s_per_m: float = 0.0) -> None:
        self.settings = settings
        cap = settings.max_damping_n_s_per_m
        if device_max_damping_n_s_per_m > 0.0:
            cap = min(cap, device_max_damping_n_s_per_m)
        self.max_damping = cap
        self.energy_j = self.min_energy_j = self.dissipated_j = 0.0
        self.active_ticks = 0
        self.last_damping_n: Vec3 = ZERO3
        self._x: Vec3 | None = None
        self._f: Vec3 = ZERO3
        self._moved: Vec3 = ZERO3

    def restart(self) -> None:
        """A new engage: the port starts empty."""
        self.energy_j = 0.0
        self._x, self._f, self._moved = None, ZERO3, ZERO3
        self.last_damping_n = ZERO3

    def step(
        self, force_n: Vec3, position_m: Vec3, dt_s: float, max_force_n: float, act: bool = True
    ) -> Vec3:
        """The force to render this tick (device frame, N), saturated at max_force_n and, when
        ``act`` and enabled, kept passive; without ``act`` (a device without actuators, a
        detached hand) it only observes."""
        x_prev, f_prev, moved_prev = self._x, self._f, self._moved
        self._x = position_m
        force_n = clipped(force_n, max_force_n)  # scaling down never makes the port active
        self.last_damping_n = ZERO3
        if x_prev is None:
            self._f = force_n
            return force_n
        moved = sub(position_m, x_prev)
        self._moved = moved
        self.energy_j -= dot(f_prev, moved)
        self.min_energy_j = min(self.min_energy_j, self.energy_j)
        if act and self.settings.enabled:
            error_m = PREDICTION_ERROR_FACTOR * norm(sub(moved, moved_prev)) + PREDICTION_FLOOR_M
            reserve = self.settings.reserve_j + norm(force_n) * error_m
            force_n = self._bounded(self._passive(force_n, moved, dt_s, reserve), moved, error_m)
        self._f = force_n
        return force_n

    def _bounded(self, force_n: Vec3, moved: Vec3, error_m: float) -> Vec3:
        """The force scaled so that the worst next tick's work on the hand is at most E."""
        worst = dot(force_n, moved) + norm(force_n) * error_m  # the most it can give the hand, J
        if worst <= max(self.energy_j, 0.0):
            return force_n
        return scale(force_n, max(self.energy_j, 0.0) / worst)

    def applied(self, force_n: Vec3) -> None:
        """The force actually rendered this tick when a later stage scaled step()'s result
        down: the observer counts the work of what the hand felt."""
        self._f = force_n

    def _passive(self, force_n: Vec3, moved: Vec3, dt_s: float, reserve_j: float) -> Vec3:
        """The force with damping (and, if need be, less push along the motion) so that the
        predicted energy stays at or above the reserve."""
        short = reserve_j - (self.energy_j - dot(force_n, moved))
        if short <= 0.0:
            return force_n
        self.active_ticks += 1
        v = scale(moved, 1.0 / dt_s)
        if self.max_damping > 0.0:
            speed2 = max(dot(v, v), self.settings.min_speed_m_s**2)
            alpha = min(short / (speed2 * dt_s), self.max_damping)
            self.last_damping_n = scale(v, -alpha)
            force_n = add(force_n, self.last_damping_n)
            self.dissipated_j += alpha * dot(v, v) * dt_s
            short = reserve_j - (self.energy_j - dot(force_n, moved))
        step = norm(moved)
        if short > 0.0 and step > 0.0:
            along = dot(force_n, moved) / step  # the push along the motion, N
            cut = min(short / step, max(along, 0.0))
            force_n = sub(force_n, scale(moved, cut / step))
            self.dissipated_j += cut * step
        return force_n


class PassivePort:
    """The device port as the loop renders it: the passivity controller, then the no-step
    guard on what it outputs (its damping, and its release of a cut, may not step the force up
    either: the controller predicts one tick ahead, and a force that stepped would change the
    handle's acceleration more than one tick can show). The guard only scales down, which keeps
    the port passive; the observer counts the work of what was rendered.

    Args:
        controller: The passivity controller.
        guard: The no-step guard (force.ForceSlew) on the rendered force.
    """

    def __init__(self, controller: PassivityController, guard: ForceSlew) -> None:
        self.controller, self.guard = controller, guard

    def render(
        self, force_n: Vec3, position_m: Vec3, dt_s: float, max_force_n: float, act: bool, step_mm: float
    ) -> Vec3:
        """The force to render this tick (device frame, N); ``step_mm``: the command's step."""
        passive = self.controller.step(force_n, position_m, dt_s, max_force_n, act)
        rendered = self.guard.apply(passive, step_mm)
        self.controller.applied(rendered)
        return rendered
