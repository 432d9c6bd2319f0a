"""The passivity observer and controller on a delayed wall, with the simulated hand."""

from __future__ import annotations

import collections
import itertools

import pytest

from pdqik.client.haptic.devices.simulated import HandScript, HandSettings, SimulatedHandDevice, Waypoint
from pdqik.client.haptic.force import ForceSlew
from pdqik.client.haptic.passivity import PassivePort, PassivityController, PassivitySettings
from pdqik.client.haptic.rotation import dot, norm, sub

DT = 0.001
WALL_M = 0.01  # the wall at x = 10 mm
K_WALL = 2000.0  # N/m


def _delayed_wall(passivity: bool, delay_ticks: int) -> tuple[PassivityController, list[float], list]:
    """A hand pushing through a wall rendered from its position ``delay_ticks`` ago, then
    letting go: the classic delayed virtual wall, through the loop's no-step guard and port."""
    script = HandScript((Waypoint(0.0, (0.0, 0.0, 0.0)), Waypoint(0.3, (0.03, 0.0, 0.0))), hold_s=1.5)
    hand = SimulatedHandDevice(script, HandSettings(hand_damping_n_s_per_m=0.5))
    pc = PassivityController(PassivitySettings(enabled=passivity, max_damping_n_s_per_m=30.0))
    guard = ForceSlew(K_WALL / 1e3, rise_per_tick_n=0.012)
    port = PassivePort(pc, ForceSlew(K_WALL / 1e3, rise_per_tick_n=0.012))
    past = collections.deque([0.0] * (delay_ticks + 1), maxlen=delay_ticks + 1)
    energies, damping = [], []
    last = (0.0, 0.0, 0.0)
    for k in itertools.count(1):
        state = hand.read(k * DT)
        if state is None:
            break
        measured = sub(state.position_m, last)  # the velocity the controller sees, times DT
        last = state.position_m
        past.append(state.position_m[0])
        wall = (-K_WALL * max(0.0, past[0] - WALL_M), 0.0, 0.0)
        step_mm = norm(measured) * 1e3
        wall = guard.apply(wall, step_mm)
        force = port.render(wall, state.position_m, DT, 20.0, True, step_mm)
        hand.write(force)
        energies.append(pc.energy_j)
        damping.append((pc.last_damping_n, measured))
    return pc, energies, damping


def test_without_the_controller_a_delayed_wall_gives_the_hand_energy_it_never_put_in():
    _, energies, _ = _delayed_wall(passivity=False, delay_ticks=30)
    assert min(energies) < -1e-3  # millijoules generated


@pytest.mark.parametrize("delay_ticks", [0, 20, 50, 100])
def test_with_the_controller_the_observed_energy_never_goes_below_zero(delay_ticks):
    pc, energies, damping = _delayed_wall(passivity=True, delay_ticks=delay_ticks)
    assert min(energies) >= 0.0
    for force, moved in damping:  # the damping only ever opposes the handle's measured velocity
        assert dot(force, moved) <= 0.0
    assert pc.min_energy_j >= 0.0


def test_the_controller_only_observes_a_port_it_may_not_act_on():
    pc = PassivityController(PassivitySettings())
    pc.step((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), DT, 5.0)
    out = pc.step((1.0, 0.0, 0.0), (0.001, 0.0, 0.0), DT, 5.0, act=False)
    assert out == (1.0, 0.0, 0.0) and pc.active_ticks == 0
    pc.step((1.0, 0.0, 0.0), (0.002, 0.0, 0.0), DT, 5.0, act=False)
    assert pc.energy_j == pytest.approx(-0.001)  # 1 N over 1 mm given to the hand: observed


def test_the_force_is_saturated_at_the_devices_limit():
    pc = PassivityController(PassivitySettings(enabled=False))
    assert norm(pc.step((30.0, 40.0, 0.0), (0.0, 0.0, 0.0), DT, 5.0)) == pytest.approx(5.0)
