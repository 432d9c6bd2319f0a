"""Device back-ends: path playback, replay files, null."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pdqik.client.haptic.devices import DeviceError, NullDevice, PathDevice, ReplayDevice, SpaceMouseDevice
from pdqik.proto.pose import Pose

REPO = Path(__file__).resolve().parents[3]


def test_path_device_plays_the_papers_circle_once_at_the_requested_speed():
    dev = PathDevice.paper_path("circle", 165.0, rate_hz=1000.0, speed_mm_s=10.0)
    assert len(dev) == pytest.approx(2 * np.pi * 19.8 / 0.01, rel=1e-3)  # 0.01 mm per tick
    first = dev.read_pose(0.0)
    assert first.position_mm == pytest.approx((19.8, 0.0, 148.5))
    assert dev.read_pose(len(dev) / 1000.0 + 0.01) is None


def test_looping_path_wraps_around():
    poses = np.tile([1.0, 2.0, 3.0, 1.0, 0.0, 0.0, 0.0], (10, 1))
    poses[:, 0] = np.arange(10)
    dev = PathDevice(poses, rate_hz=100.0, loop=True)
    assert dev.read_pose(0.105).position_mm[0] == 0.0  # tick 10 -> 0


def test_replay_device_follows_its_own_time_stamps(tmp_path):
    f = tmp_path / "moves.csv"
    f.write_text("t_s,x_mm,y_mm,z_mm,qw,qx,qy,qz\n0.0,0,0,150,1,0,0,0\n0.5,5,0,150,1,0,0,0\n")
    dev = ReplayDevice(f)
    assert dev.read_pose(0.2).position_mm == (0.0, 0.0, 150.0)
    assert dev.read_pose(0.6) is None
    assert dev.read_pose(0.5).position_mm == (5.0, 0.0, 150.0)


def test_replay_reads_json_lines(tmp_path):
    f = tmp_path / "moves.jsonl"
    f.write_text('{"t_s": 0, "x_mm": 1, "y_mm": 2, "z_mm": 3, "qw": 1, "qx": 0, "qy": 0, "qz": 0}\n')
    assert ReplayDevice(f).read_pose(0.0).position_mm == (1.0, 2.0, 3.0)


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
    assert dev.read_pose(0.0).position_mm == (19.8, 0.0, 148.5)
    assert dev.read_pose(1.0) is not None and dev.read_pose(1.001) is None
    x, y, z = dev.read_pose(0.5).position_mm
    assert math.hypot(x, y) == pytest.approx(19.8, abs=1e-4) and z == 148.5


def test_missing_replay_file_is_a_named_error(tmp_path):
    with pytest.raises(DeviceError, match=r"cannot read replay file"):
        ReplayDevice(tmp_path / "none.csv")


def test_null_device_holds_its_pose_and_records_the_force():
    dev = NullDevice(Pose((0.0, 0.0, 165.0)))
    assert dev.read_pose(123.0).position_mm == (0.0, 0.0, 165.0)
    dev.write_force((0.1, 0.0, 0.0))
    assert dev.last_force_n == (0.1, 0.0, 0.0)


def test_spacemouse_without_its_package_says_how_to_get_it():
    try:
        import pyspacemouse  # noqa: F401
    except ImportError:
        with pytest.raises(DeviceError, match=r"pip install '\.\[spacemouse\]' \(in the pdqik checkout\)"):
            SpaceMouseDevice(Pose((0.0, 0.0, 150.0)))
    else:
        with pytest.raises(DeviceError, match=r"no SpaceMouse found"):
            SpaceMouseDevice(Pose((0.0, 0.0, 150.0)))
