"""Device motion to robot targets: scale, frame, orientation mapped or locked, the anchor."""

from __future__ import annotations

import math

import pytest

from pdqik.client.errors import ClientOptionsError
from pdqik.client.haptic.devices.model import DeviceState
from pdqik.client.haptic.mapping import Mapping, MappingSettings, fitted_scale
from pdqik.client.haptic.rotation import from_rpy_deg, norm, q_mul, rotation_vector
from pdqik.proto.pose import Pose

ROBOT = Pose((10.0, -5.0, 148.5))


def _turn_z(deg: float):
    return from_rpy_deg(0.0, 0.0, deg)


def test_an_engage_never_moves_the_target_wherever_the_handle_is():
    mapping = Mapping(MappingSettings(position_scale=2.0))
    handle = DeviceState((0.031, -0.02, 0.007), _turn_z(40.0))
    mapping.anchor(handle, ROBOT)
    target = mapping.target(handle)
    assert target.position_mm == pytest.approx(ROBOT.position_mm)
    assert target.orientation_wxyz == pytest.approx(ROBOT.orientation_wxyz)


def test_the_target_moves_by_the_scaled_handle_motion_in_millimetres():
    mapping = Mapping(MappingSettings(position_scale=3.0))
    mapping.anchor(DeviceState((0.01, 0.0, 0.0)), ROBOT)
    target = mapping.target(DeviceState((0.012, 0.001, -0.0005)))  # moved 2, 1, -0.5 mm
    assert target.position_mm == pytest.approx((16.0, -2.0, 147.0))


def test_a_camera_frame_turns_the_hands_axes_into_the_cameras():
    camera = _turn_z(90.0)  # the camera looks along the base's y: the hand's x is the base's y
    mapping = Mapping(MappingSettings(frame_wxyz=camera))
    mapping.anchor(DeviceState((0.0, 0.0, 0.0)), ROBOT)
    moved = mapping.target(DeviceState((0.001, 0.0, 0.0))).position_mm
    assert moved == pytest.approx((10.0, -4.0, 148.5))
    force = mapping.to_device((0.0, 1.0, 0.0))  # a push along the base's y is along the hand's x
    assert force == pytest.approx((1.0, 0.0, 0.0))


def test_mapped_orientation_turns_the_tip_as_the_handle_turns_and_locked_keeps_it():
    start = DeviceState((0.0, 0.0, 0.0), _turn_z(10.0))
    turned = DeviceState((0.0, 0.0, 0.0), q_mul(from_rpy_deg(20.0, 0.0, 0.0), _turn_z(10.0)))
    mapped = Mapping(MappingSettings(orientation="mapped"))
    mapped.anchor(start, ROBOT)
    angle = norm(rotation_vector(mapped.target(turned).orientation_wxyz))
    assert angle == pytest.approx(math.radians(20.0))
    locked = Mapping(MappingSettings(orientation="locked"))
    locked.anchor(start, ROBOT)
    assert locked.target(turned).orientation_wxyz == ROBOT.orientation_wxyz


def test_the_force_on_the_hand_is_scaled_by_the_force_scale():
    mapping = Mapping(MappingSettings(force_scale=0.5))
    assert mapping.to_device((2.0, 0.0, -1.0)) == pytest.approx((1.0, 0.0, -0.5))


def test_the_fit_maps_the_devices_reach_onto_a_fraction_of_the_robots_length():
    # a Touch reaches 60 mm from its centre; half the paper robot's 165 mm is 82.5 mm
    assert fitted_scale(0.06, 165.0, 0.5) == pytest.approx(82.5 / 60.0)
    with pytest.raises(
        ClientOptionsError, match=r"device workspace_radius_m = 0.0, allowed a finite number > 0"
    ):
        fitted_scale(0.0, 165.0)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"position_scale": 0.0}, r"position_scale = 0.0, allowed 0.001 to 1000 robot mm per device mm"),
        ({"orientation": "free"}, r"orientation = 'free', allowed 'mapped' or 'locked'"),
        ({"force_scale": math.nan}, r"force_scale = nan"),
    ],
)
def test_bad_mapping_settings_are_named_errors(kwargs, match):
    with pytest.raises(ClientOptionsError, match=match):
        MappingSettings(**kwargs)


def test_an_absolute_device_is_its_own_target():
    mapping = Mapping(MappingSettings(position_scale=5.0), absolute=True)
    target = mapping.target(DeviceState((0.0198, 0.0, 0.1485)))
    assert target.position_mm == pytest.approx((19.8, 0.0, 148.5))
