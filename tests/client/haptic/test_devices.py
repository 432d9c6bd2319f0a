"""Device back-ends: path playback, replay files, null, the simulated hand, the SpaceMouse's
missing pieces (through a stand-in for pyspacemouse's documented API)."""

from __future__ import annotations

import math
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from pdqik.client.haptic.devices import DeviceError, NullDevice, PathDevice, ReplayDevice
from pdqik.client.haptic.devices.model import MM_PER_M
from pdqik.client.haptic.devices.simulated import HandScript, HandSettings, SimulatedHandDevice, Waypoint
from pdqik.client.haptic.mapping import Mapping, MappingSettings
from pdqik.proto.pose import Pose

REPO = Path(__file__).resolve().parents[3]


def _target(device, t_s: float) -> Pose:
    state = device.read(t_s)
    assert state is not None
    return Mapping(MappingSettings(), absolute=True).target(state)


def test_path_device_plays_the_papers_circle_once_at_the_requested_speed():
    dev = PathDevice.paper_path("circle", 165.0, rate_hz=1000.0, speed_mm_s=10.0)
    assert len(dev) == pytest.approx(2 * np.pi * 19.8 / 0.01, rel=1e-3)  # 0.01 mm per tick
    assert _target(dev, 0.0).position_mm == pytest.approx((19.8, 0.0, 148.5))
    assert dev.read(len(dev) / 1000.0 + 0.01) is None
    assert dev.info.absolute and not dev.info.renders_force


def test_a_scripted_device_reports_si_units_that_map_back_to_the_same_millimetres():
    poses = np.tile([1.0, 2.0, 3.0, 1.0, 0.0, 0.0, 0.0], (10, 1))
    poses[:, 0] = np.arange(10)
    dev = PathDevice(poses, rate_hz=100.0, loop=True)
    state = dev.read(0.05)
    assert state is not None and state.position_m == pytest.approx((5.0 / MM_PER_M, 0.002, 0.003))
    assert _target(dev, 0.105).position_mm[0] == 0.0  # tick 10 wraps to 0


def test_replay_device_follows_its_own_time_stamps(tmp_path):
    f = tmp_path / "moves.csv"
    f.write_text("t_s,x_mm,y_mm,z_mm,qw,qx,qy,qz\n0.0,0,0,150,1,0,0,0\n0.5,5,0,150,1,0,0,0\n")
    dev = ReplayDevice(f)
    assert _target(dev, 0.2).position_mm == pytest.approx((0.0, 0.0, 150.0))
    assert dev.read(0.6) is None
    assert _target(dev, 0.5).position_mm == pytest.approx((5.0, 0.0, 150.0))


def test_replay_reads_json_lines(tmp_path):
    f = tmp_path / "moves.jsonl"
    f.write_text('{"t_s": 0, "x_mm": 1, "y_mm": 2, "z_mm": 3, "qw": 1, "qx": 0, "qy": 0, "qz": 0}\n')
    assert _target(ReplayDevice(f), 0.0).position_mm == pytest.approx((1.0, 2.0, 3.0))


@pytest.mark.parametrize(
    "text,match",
    [
        ("t_s,x_mm\n0,1\n", r"record 1 needs the numeric fields"),
        ("t_s,x_mm,y_mm,z_mm,qw,qx,qy,qz\n", r"no poses"),
        ("t_s,x_mm,y_mm,z_mm,qw,qx,qy,qz\n1,0,0,0,1,0,0,0\n0,0,0,0,1,0,0,0\n", r"t_s must not decrease"),
        ("t_s,x_mm,y_mm,z_mm,qw,qx,qy,qz\n0,nan,0,0,1,0,0,0\n", r"non-finite"),
        ("t_s,x_mm,y_mm,z_mm,qw,qx,qy,qz\n0,0,0,150,1,0,0,0.1\n", r"norm 1.00499, allowed 1 \+- 0.001"),
        ('{"t_s": 0, "x_mm": 1,\n', r"bad.jsonl: record 1 is not JSON \(Expecting"),
    ],
    ids=["fields", "empty", "order", "nan", "quaternion", "json"],
)
def test_bad_replay_files_are_named_errors(tmp_path, text, match):
    f = tmp_path / ("bad.jsonl" if text.startswith("{") else "bad.csv")
    f.write_text(text)
    with pytest.raises(DeviceError, match=match):
        ReplayDevice(f)


def test_comment_lines_are_skipped_and_records_are_counted_without_them(tmp_path):
    f = tmp_path / "moves.csv"
    f.write_text(
        "# a comment\nt_s,x_mm,y_mm,z_mm,qw,qx,qy,qz\n# another\n"
        "0,1,2,3,1,0,0,0\n1,0,0,0,1,0,0,0\n0,0,0,0,1,0,0,0\n"
    )
    with pytest.raises(DeviceError, match=r"record 3 has t_s = 0 after 1; sort"):
        ReplayDevice(f)


def test_the_documented_example_file_is_one_second_of_the_papers_circle():
    dev = ReplayDevice(REPO / "docs" / "examples" / "replay.csv")
    assert _target(dev, 0.0).position_mm == pytest.approx((19.8, 0.0, 148.5))
    assert dev.read(1.0) is not None and dev.read(1.001) is None
    x, y, z = _target(dev, 0.5).position_mm
    assert math.hypot(x, y) == pytest.approx(19.8, abs=1e-4) and z == pytest.approx(148.5)


def test_missing_replay_file_is_a_named_error(tmp_path):
    with pytest.raises(DeviceError, match=r"cannot read replay file"):
        ReplayDevice(tmp_path / "none.csv")


def test_null_device_holds_its_pose_and_records_the_force():
    dev = NullDevice(Pose((0.0, 0.0, 165.0)))
    assert _target(dev, 123.0).position_mm == pytest.approx((0.0, 0.0, 165.0))
    dev.write((0.1, 0.0, 0.0))
    assert dev.last_force_n == (0.1, 0.0, 0.0)


def test_the_simulated_hand_brings_the_handle_to_its_intent_and_yields_to_a_force():
    script = HandScript((Waypoint(0.0, (0.02, 0.0, 0.0)),), hold_s=3.0)
    dev = SimulatedHandDevice(script, HandSettings())
    for k in range(1, 2001):
        state = dev.read(k * 0.001)
    assert state is not None and state.position_m == pytest.approx((0.02, 0.0, 0.0), abs=1e-5)
    dev.write((-1.0, 0.0, 0.0))  # 1 N against a hand of 200 N/m: 5 mm back
    for k in range(2001, 3001):
        state = dev.read(k * 0.001)
    assert state is not None and state.position_m[0] == pytest.approx(0.015, abs=1e-4)
    assert dev.read(3.5) is None  # the script's end


def _fake_spacemouse(monkeypatch, module: types.ModuleType | None, import_error: Exception | None = None):
    if import_error is not None:

        class Finder:
            def find_spec(self, name, path=None, target=None):
                if name == "pyspacemouse":
                    raise import_error

        monkeypatch.setattr(sys, "meta_path", [Finder(), *sys.meta_path])
        monkeypatch.delitem(sys.modules, "pyspacemouse", raising=False)
    else:
        monkeypatch.setitem(sys.modules, "pyspacemouse", module)


def test_spacemouse_without_its_package_says_how_to_get_it(monkeypatch):
    from pdqik.client.haptic.devices.spacemouse import SpaceMouseDevice

    _fake_spacemouse(monkeypatch, None, ImportError("No module named 'pyspacemouse'"))
    with pytest.raises(DeviceError, match=r"pip install '\.\[spacemouse\]' \(in the pdqik checkout\)"):
        SpaceMouseDevice()


def test_spacemouse_without_libhidapi_is_one_named_line(monkeypatch):
    from pdqik.client.haptic.devices.spacemouse import SpaceMouseDevice

    # easyhid's cffi dlopen of libhidapi fails while pyspacemouse is imported
    _fake_spacemouse(monkeypatch, None, OSError("cannot load library 'libhidapi-hidraw.so.0'"))
    with pytest.raises(DeviceError, match=r"could not load the HID library libhidapi \(cannot load library"):
        SpaceMouseDevice()


@pytest.mark.parametrize("opened", [False, "raise"])
def test_spacemouse_without_a_device_is_one_named_line(monkeypatch, opened):
    from pdqik.client.haptic.devices.spacemouse import SpaceMouseDevice

    fake = types.ModuleType("pyspacemouse")

    def open_():  # 1.x returns False, 2.x raises when no device answers
        if opened == "raise":
            raise RuntimeError("No connected or supported devices found.")
        return False

    fake.open = open_  # type: ignore[attr-defined]
    _fake_spacemouse(monkeypatch, fake)
    with pytest.raises(DeviceError, match=r"no SpaceMouse found .*plug it in"):
        SpaceMouseDevice()


def test_spacemouse_deflection_moves_a_software_handle_that_homing_recentres(monkeypatch):
    from pdqik.client.haptic.devices.spacemouse import FULL_SPEED_M_S, SpaceMouseDevice

    state = types.SimpleNamespace(x=1.0, y=0.0, z=-0.5, roll=0.0, pitch=0.0, yaw=0.0, buttons=[1, 0])
    handle = types.SimpleNamespace(read=lambda: state, close=lambda: None)
    fake = types.ModuleType("pyspacemouse")
    fake.open = lambda: handle  # type: ignore[attr-defined]  # 2.x: a device object
    _fake_spacemouse(monkeypatch, fake)
    dev = SpaceMouseDevice()
    dev.read(0.0)
    reading = dev.read(0.1)
    assert reading is not None
    assert reading.position_m == pytest.approx((0.1 * FULL_SPEED_M_S, 0.0, -0.05 * FULL_SPEED_M_S))
    assert reading.buttons == (True, False)
    dev.recentre()
    assert dev.read(0.1).position_m == (0.0, 0.0, 0.0)  # type: ignore[union-attr]
