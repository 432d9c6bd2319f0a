"""Clutch and homing: when the hand steers the robot."""

from __future__ import annotations

import pytest

from pdqik.client.errors import ClientOptionsError
from pdqik.client.haptic.clutch import Clutch, ClutchSettings, HomingTimeoutError, Phase
from pdqik.client.haptic.devices.model import DeviceInfo, DeviceState

FORCE_DEVICE = DeviceInfo("sim", 0.1, max_force_n=5.0, buttons=1, clutch="hold")
STILL = (0.0, 0.0, 0.0)


def _at(x: float, pressed: bool = False) -> DeviceState:
    return DeviceState((x, 0.0, 0.0), buttons=(pressed,))


def test_homing_pulls_the_handle_to_its_centre_and_ends_there_before_any_engage():
    clutch = Clutch(ClutchSettings(), FORCE_DEVICE)
    assert clutch.phase == Phase.HOMING
    pull = clutch.homing_force_n(_at(0.01), STILL)
    assert pull[0] < 0.0  # towards the centre
    assert clutch.update(_at(0.01), STILL, 0.0) is None
    assert clutch.update(_at(0.0005), STILL, 0.5) == "homed"
    assert clutch.update(_at(0.0005), STILL, 0.501) == "engaged"  # hold mode, button up
    assert [k for _, k in clutch.events] == ["homed", "engaged"]


def test_a_handle_held_away_from_its_centre_is_a_named_homing_timeout():
    clutch = Clutch(ClutchSettings(homing_timeout_s=1.0), FORCE_DEVICE)
    clutch.update(_at(0.03), STILL, 0.0)
    with pytest.raises(HomingTimeoutError, match=r"30.0 mm away\): let go of the handle"):
        clutch.update(_at(0.03), STILL, 1.5)


def test_hold_mode_detaches_while_the_button_is_held():
    clutch = Clutch(ClutchSettings(), FORCE_DEVICE)
    clutch.update(_at(0.0), STILL, 0.0)  # homed
    assert clutch.update(_at(0.0), STILL, 0.1) == "engaged"
    assert clutch.update(_at(0.0, True), STILL, 0.2) == "detached"
    assert clutch.update(_at(0.02, True), STILL, 0.3) is None
    assert clutch.update(_at(0.02), STILL, 0.4) == "engaged"


def test_toggle_mode_switches_at_each_press():
    clutch = Clutch(ClutchSettings(mode="toggle"), DeviceInfo("keys", 0.1, buttons=1, virtual_position=True))
    clutch.homed_virtually(0.0)
    assert clutch.update(_at(0.0), STILL, 0.1) is None  # waits for the first press
    assert clutch.update(_at(0.0, True), STILL, 0.2) == "engaged"
    assert clutch.update(_at(0.0, True), STILL, 0.3) is None  # still held: no second switch
    assert clutch.update(_at(0.0), STILL, 0.4) is None
    assert clutch.update(_at(0.0, True), STILL, 0.5) == "detached"


def test_a_device_without_buttons_engages_once_homed_and_stays_engaged():
    clutch = Clutch(ClutchSettings(), DeviceInfo("path", 0.0, absolute=True))
    assert clutch.phase == Phase.DETACHED and clutch.mode == "none"
    assert clutch.update(_at(0.0, True), STILL, 0.0) == "engaged"
    assert clutch.update(_at(0.0, True), STILL, 0.1) is None


def test_bad_clutch_settings_are_named_errors():
    with pytest.raises(
        ClientOptionsError, match=r"clutch mode = 'pedal', allowed 'hold', 'toggle' or 'none'"
    ):
        ClutchSettings(mode="pedal")  # type: ignore[arg-type]
    with pytest.raises(ClientOptionsError, match=r"clutch_button = 40, allowed 0 to 31"):
        ClutchSettings(button=40)
