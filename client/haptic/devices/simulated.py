"""A simulated device held by a simulated hand, for tests, benchmarks and the demo.

The handle has a mass and the device some friction; the hand holds it through an impedance
(a spring and a damper) towards where the operator means it to be (the *intent*), which a
script moves over time, with the clutch button pressed or not. Each read integrates the
handle's motion since the last read under the force the loop rendered meanwhile (held constant
over the tick, as a real device's amplifier does):

    m a = F_rendered + k_hand (x_intent - x) - b_hand v - b_device v

Its clock is the loop's: a loop on simulated time (HapticSettings.sim_time) makes every run
the same on a fast or a slow machine, except for what the real server answers.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

from pdqik.client.haptic.checks import check_positive, check_range
from pdqik.client.haptic.devices.model import DeviceInfo, DeviceState, HapticDevice
from pdqik.client.haptic.rotation import ZERO3, Vec3, add, scale, sub


@dataclass(frozen=True)
class Waypoint:
    """Where the hand means the handle to be from ``t_s`` on (reached linearly from the previous
    waypoint), and whether it holds the clutch button.

    Attributes:
        t_s: Time since the loop started, s.
        intent_m: The intended handle position, device frame, m.
        clutch: The clutch button is held.
    """

    t_s: float
    intent_m: Vec3
    clutch: bool = False


@dataclass(frozen=True)
class HandSettings:
    """The simulated handle and hand.

    Attributes:
        mass_kg: Handle and hand, kg.
        device_damping_n_s_per_m: The device's own friction, N s/m.
        hand_stiffness_n_per_m: How firmly the hand holds the handle at its intent, N/m.
        hand_damping_n_s_per_m: The hand's damping, N s/m.
        workspace_radius_m: The device's reach from its centre, m.
        max_force_n: The device's force limit, N.
        max_damping_n_s_per_m: The largest damping it renders stably, N s/m.
        substeps: Integration steps per read.
    """

    mass_kg: float = 0.15
    device_damping_n_s_per_m: float = 0.5
    hand_stiffness_n_per_m: float = 200.0
    hand_damping_n_s_per_m: float = 3.0
    workspace_radius_m: float = 0.1
    max_force_n: float = 8.0
    max_damping_n_s_per_m: float = 20.0
    substeps: int = 10

    def __post_init__(self) -> None:
        check_positive("mass_kg", self.mass_kg, "kg")
        check_range("device_damping_n_s_per_m", self.device_damping_n_s_per_m, 0.0, 1e3, "N s/m")
        check_range("hand_stiffness_n_per_m", self.hand_stiffness_n_per_m, 0.0, 1e5, "N/m")
        check_range("hand_damping_n_s_per_m", self.hand_damping_n_s_per_m, 0.0, 1e3, "N s/m")
        check_range("substeps", self.substeps, 1, 1000, "")


@dataclass(frozen=True)
class HandScript:
    """The operator's plan: waypoints in time order; the run ends after the last one's
    ``hold_s``.

    Attributes:
        waypoints: The plan (the first one's intent is where the hand starts).
        hold_s: How long the hand stays at the last waypoint before the run ends, s.
    """

    waypoints: tuple[Waypoint, ...]
    hold_s: float = 1.0

    @property
    def end_s(self) -> float:
        """When the run ends, s."""
        return self.waypoints[-1].t_s + self.hold_s if self.waypoints else self.hold_s

    def at(self, t_s: float) -> tuple[Vec3, bool]:
        """(the intent, the clutch held) at t_s."""
        pts = self.waypoints
        if not pts or t_s <= pts[0].t_s:
            return (pts[0].intent_m, pts[0].clutch) if pts else (ZERO3, False)
        for a, b in itertools.pairwise(pts):
            if t_s < b.t_s:
                f = (t_s - a.t_s) / (b.t_s - a.t_s) if b.t_s > a.t_s else 1.0
                return add(a.intent_m, scale(sub(b.intent_m, a.intent_m), f)), a.clutch
        return pts[-1].intent_m, pts[-1].clutch


class SimulatedHandDevice(HapticDevice):
    """A device under a simulated hand that moves under the rendered force.

    Args:
        script: The hand's plan.
        hand: The handle's and hand's dynamics.
        start_m: Where the handle starts (homing brings it to the centre), device frame, m.

    Attributes:
        trace_t_s, trace_position_m, trace_intent_m: Every read's time, handle and intent.
    """

    def __init__(self, script: HandScript, hand: HandSettings | None = None, start_m: Vec3 = ZERO3) -> None:
        super().__init__()
        self.script, self.hand = script, hand or HandSettings()
        h = self.hand
        self.info = DeviceInfo(
            name="simulated",
            workspace_radius_m=h.workspace_radius_m,
            max_force_n=h.max_force_n,
            max_damping_n_s_per_m=h.max_damping_n_s_per_m,
            buttons=1,
            clutch="hold",
        )
        self.position_m, self.velocity_m_s = start_m, ZERO3
        self._t = 0.0
        self.trace_t_s: list[float] = []
        self.trace_position_m: list[Vec3] = []
        self.trace_intent_m: list[Vec3] = []

    def read(self, t_s: float) -> DeviceState | None:
        if t_s > self.script.end_s:
            return None
        intent, clutch = self.script.at(t_s)
        self._integrate(t_s - self._t, intent)
        self._t = t_s
        self.trace_t_s.append(t_s)
        self.trace_position_m.append(self.position_m)
        self.trace_intent_m.append(intent)
        return DeviceState(self.position_m, buttons=(clutch,))

    def _integrate(self, dt_s: float, intent: Vec3) -> None:
        """Semi-implicit Euler over dt_s in ``substeps`` steps, the force held."""
        if dt_s <= 0.0:
            return
        h = self.hand
        n = h.substeps
        step = dt_s / n
        b = h.hand_damping_n_s_per_m + h.device_damping_n_s_per_m
        x, v, f = self.position_m, self.velocity_m_s, self.last_force_n
        for _ in range(n):
            spring = scale(sub(intent, x), h.hand_stiffness_n_per_m)
            accel = scale(sub(add(f, spring), scale(v, b)), 1.0 / h.mass_kg)
            v = add(v, scale(accel, step))
            x = add(x, scale(v, step))
        self.position_m, self.velocity_m_s = x, v
