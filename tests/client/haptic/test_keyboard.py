"""The keyboard back-end on a real pseudo-terminal: the keys typed, in the ticks they are taken."""

from __future__ import annotations

import os
import pty

import pytest

from pdqik.client.haptic.devices.keyboard import KeyboardDevice


@pytest.fixture
def typed():
    leader, follower = pty.openpty()
    device = KeyboardDevice(step_mm=1.0, fd=follower)
    try:
        yield device, lambda keys: os.write(leader, keys)
    finally:
        device.close()
        os.close(leader)
        os.close(follower)


def test_a_clutch_press_gets_a_tick_of_its_own_between_the_moves_typed_around_it(typed):
    device, type_ = typed
    type_(b"\x1b[C" * 2 + b" " + b"\x1b[A" * 3)  # right, right, clutch, up x3: one read
    first = device.read(0.0)
    assert first is not None and first.buttons == (False,)
    assert first.position_m == pytest.approx((0.002, 0.0, 0.0))  # the moves before the press
    second = device.read(0.001)
    assert second is not None and second.buttons == (True,)
    assert second.position_m == pytest.approx((0.002, 0.0, 0.0))  # the press alone
    third = device.read(0.002)
    assert third is not None and third.buttons == (False,)
    assert third.position_m == pytest.approx((0.002, 0.003, 0.0))  # the moves after it


def test_moves_typed_just_before_quit_are_steered_before_the_loop_ends(typed):
    device, type_ = typed
    type_(b"\x1b[A" * 3 + b"q")
    state = device.read(0.0)
    assert state is not None and state.position_m == pytest.approx((0.0, 0.003, 0.0))
    assert device.read(0.001) is None
