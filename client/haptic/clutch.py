"""Clutch and homing: when the hand steers the robot.

    HOMING  -> the handle is brought to its workspace centre (a soft spring and damper on a
               device with actuators; a software position is simply re-centred), robot held
    DETACHED-> the robot holds the last target; no force; the hand may move the handle freely
    ENGAGED -> the handle steers the robot from where it is (the mapping re-anchors at every
               engage, so the target never jumps and the force ramps in from 0)

The clutch button works as the device's info says (or as set): "hold" detaches while it is
held (a pedal, a stylus button), "toggle" switches at each press (a key), "none" engages once
homing is done. The first engage after homing needs the button released (hold) or pressed
(toggle).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from pdqik.client.errors import ClientError, ClientOptionsError
from pdqik.client.haptic.checks import check_range
from pdqik.client.haptic.devices.model import ClutchMode, DeviceInfo, DeviceState
from pdqik.client.haptic.rotation import Vec3, clipped, norm, scale, sub


class Phase(IntEnum):
    """What the hand does now."""

    HOMING = 0
    DETACHED = 1
    ENGAGED = 2


class HomingTimeoutError(ClientError):
    """The handle did not settle at its workspace centre in time (held away from it?)."""


@dataclass(frozen=True)
class ClutchSettings:
    """Clutch and homing.

    Attributes:
        button: The clutch button's index.
        mode: "hold", "toggle" or "none"; None: the device's own.
        homing_stiffness_n_per_m: The homing spring, N/m.
        homing_damping_n_s_per_m: The homing damper, N s/m.
        homing_max_force_n: The homing force's limit, N.
        homing_tolerance_m: Homed within this distance of the centre, m ...
        homing_speed_m_s: ... and slower than this, m/s.
        homing_timeout_s: Give up homing after this long, s.
    """

    button: int = 0
    mode: ClutchMode | None = None
    homing_stiffness_n_per_m: float = 100.0
    homing_damping_n_s_per_m: float = 5.0
    homing_max_force_n: float = 1.5
    homing_tolerance_m: float = 0.002
    homing_speed_m_s: float = 0.01
    homing_timeout_s: float = 10.0

    def __post_init__(self) -> None:
        check_range("clutch_button", self.button, 0, 31, "", "the index of one of the device's buttons")
        if self.mode not in (None, "hold", "toggle", "none"):
            raise ClientOptionsError(f"clutch mode = {self.mode!r}, allowed 'hold', 'toggle' or 'none'")
        check_range("homing_stiffness_n_per_m", self.homing_stiffness_n_per_m, 0.0, 1e4, "N/m")
        check_range("homing_damping_n_s_per_m", self.homing_damping_n_s_per_m, 0.0, 1e3, "N s/m")
        check_range("homing_max_force_n", self.homing_max_force_n, 0.0, 20.0, "N")
        check_range("homing_tolerance_m", self.homing_tolerance_m, 1e-5, 0.1, "m")
        check_range("homing_speed_m_s", self.homing_speed_m_s, 1e-5, 1.0, "m/s")
        check_range("homing_timeout_s", self.homing_timeout_s, 0.0, 600.0, "s")


class Clutch:
    """The phase machine of one run.

    Args:
        settings: Button, mode, homing.
        info: The device's capabilities (its default clutch mode, whether it renders force).

    Attributes:
        phase: The current phase.
        events: (t_s, "homed" | "engaged" | "detached") in order.
    """

    def __init__(self, settings: ClutchSettings, info: DeviceInfo) -> None:
        self.settings, self.info = settings, info
        self.mode: ClutchMode = settings.mode or info.clutch
        if info.buttons == 0:
            self.mode = "none"
        self.phase = Phase.DETACHED if info.absolute else Phase.HOMING
        self.events: list[tuple[float, str]] = []
        self._was_pressed = False
        self._homing_since: float | None = None

    def count(self, kind: str) -> int:
        """How many events of one kind happened."""
        return sum(1 for _, k in self.events if k == kind)

    def update(self, state: DeviceState, velocity_m_s: Vec3, t_s: float) -> str | None:
        """Advances the phase for one reading; returns the event it made, if any.

        Raises:
            HomingTimeoutError: homing took longer than homing_timeout_s.
        """
        pressed = state.pressed(self.settings.button)
        rising = pressed and not self._was_pressed
        self._was_pressed = pressed
        if self.phase == Phase.HOMING:
            return self._home(state, velocity_m_s, t_s)
        if self.mode == "none":
            engage = True
        elif self.mode == "hold":
            engage = not pressed
        else:
            toggled = self.phase == Phase.DETACHED  # a press switches; no press keeps the phase
            engage = toggled if rising else self.phase == Phase.ENGAGED
        if engage and self.phase == Phase.DETACHED:
            return self._event(Phase.ENGAGED, "engaged", t_s)
        if not engage and self.phase == Phase.ENGAGED:
            return self._event(Phase.DETACHED, "detached", t_s)
        return None

    def _home(self, state: DeviceState, velocity_m_s: Vec3, t_s: float) -> str | None:
        s = self.settings
        if self._homing_since is None:
            self._homing_since = t_s
        if norm(state.position_m) <= s.homing_tolerance_m and norm(velocity_m_s) <= s.homing_speed_m_s:
            return self._event(Phase.DETACHED, "homed", t_s)
        if t_s - self._homing_since > s.homing_timeout_s:
            raise HomingTimeoutError(
                f"homing did not bring the handle within {s.homing_tolerance_m * 1e3:g} mm of its centre "
                f"in {s.homing_timeout_s:g} s (it is {norm(state.position_m) * 1e3:.1f} mm away): let "
                "go of the handle during homing, or raise --homing-timeout-s"
            )
        return None

    def homed_virtually(self, t_s: float) -> None:
        """A software position was re-centred: homing is done."""
        if self.phase == Phase.HOMING:
            self._event(Phase.DETACHED, "homed", t_s)

    def _event(self, phase: Phase, kind: str, t_s: float) -> str:
        self.phase = phase
        self.events.append((t_s, kind))
        return kind

    def homing_force_n(self, state: DeviceState, velocity_m_s: Vec3) -> Vec3:
        """The force that brings the handle to its centre, N (device frame)."""
        s = self.settings
        pull = scale(state.position_m, -s.homing_stiffness_n_per_m)
        return clipped(sub(pull, scale(velocity_m_s, s.homing_damping_n_s_per_m)), s.homing_max_force_n)
