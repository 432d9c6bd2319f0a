"""From the device to the robot and back: position scale, orientation (mapped or locked), the
device's frame in the robot's base frame (or a camera's), the workspace fit, and the one unit
conversion (device metres to the contract's millimetres).

While engaged, the target is anchored: at each engage the device's pose is paired with the
robot's (the pose the robot holds), and the target moves from there by the device's motion
since, scaled and turned into the base frame:

    p_target = p_robot_anchor + scale * R_frame (x_device - x_device_anchor) * 1000 mm/m
    q_target = (R_frame q_device q_device_anchor^-1 R_frame^-1) q_robot_anchor   (mapped)
    q_target = q_robot_anchor                                                   (locked)

So an engage never moves the target: the robot stays where it is and the device re-anchors.
Absolute devices (scripted sources) bypass the anchor: their pose is the target.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from pdqik.client.errors import ClientOptionsError
from pdqik.client.haptic.checks import check_positive, check_range
from pdqik.client.haptic.devices.model import MM_PER_M, DeviceState
from pdqik.client.haptic.rotation import (
    IDENTITY,
    Quat,
    Vec3,
    add,
    q_conj,
    q_mul,
    q_normalized,
    rotate,
    scale,
    sub,
)
from pdqik.proto.pose import Pose

OrientationMode = Literal["mapped", "locked"]


def fitted_scale(device_radius_m: float, robot_length_mm: float, fraction: float = 0.5) -> float:
    """The position scale (robot mm per device mm) that maps the device's workspace radius onto
    ``fraction`` of the robot's length: the robot's reachable workspace lies within its length of
    the base, and ``fraction`` 0.5 lets the device's whole reach span the middle of it.

    Raises:
        pdqik.client.errors.ClientOptionsError: a radius, length or fraction that is not > 0.
    """
    radius_mm = check_positive("device workspace_radius_m", device_radius_m, "m") * MM_PER_M
    length = check_positive("robot length", robot_length_mm, "mm")
    return check_positive("workspace fraction", fraction, "") * length / radius_mm


@dataclass(frozen=True)
class MappingSettings:
    """How device motion becomes robot motion.

    Attributes:
        position_scale: Robot mm per device mm (> 0; fitted_scale gives the workspace fit).
        orientation: "mapped": the tip turns as the handle turns (in the base frame);
            "locked": the tip keeps the orientation it had at the engage.
        frame_wxyz: The device frame's orientation in the robot's base frame (identity: the
            device's axes are the base's; a camera's orientation: the operator moves in the
            camera's view).
        force_scale: Newtons on the hand per newton of the robot-side force (> 0).
    """

    position_scale: float = 1.0
    orientation: OrientationMode = "mapped"
    frame_wxyz: Quat = IDENTITY
    force_scale: float = 1.0

    def __post_init__(self) -> None:
        check_range("position_scale", self.position_scale, 1e-3, 1e3, "robot mm per device mm")
        check_range("force_scale", self.force_scale, 1e-3, 1e3, "N per N")
        if self.orientation not in ("mapped", "locked"):
            raise ClientOptionsError(f"orientation = {self.orientation!r}, allowed 'mapped' or 'locked'")
        object.__setattr__(self, "frame_wxyz", q_normalized(self.frame_wxyz))


class Mapping:
    """Device pose to robot target, and robot-side force to the device's frame.

    Args:
        settings: Scale, orientation mode, frame, force scale.
        absolute: The device's poses are targets already (no anchor).
    """

    def __init__(self, settings: MappingSettings, absolute: bool = False) -> None:
        self.settings, self.absolute = settings, absolute
        self._frame = settings.frame_wxyz
        self._device_anchor: DeviceState | None = None
        self._robot_anchor = Pose((0.0, 0.0, 0.0))
        self._k = settings.position_scale * MM_PER_M  # robot mm per device m

    def anchor(self, device: DeviceState, robot: Pose) -> None:
        """Pairs the device's pose with the robot's: the target is ``robot`` at this reading."""
        self._device_anchor, self._robot_anchor = device, robot

    def target(self, device: DeviceState) -> Pose:
        """The tip target for a device reading (base frame, mm)."""
        if self.absolute:
            x, y, z = device.position_m
            return Pose((x * MM_PER_M, y * MM_PER_M, z * MM_PER_M), device.orientation_wxyz)
        anchor = self._device_anchor
        if anchor is None:
            return self._robot_anchor
        moved = scale(rotate(self._frame, sub(device.position_m, anchor.position_m)), self._k)
        position = add(self._robot_anchor.position_mm, moved)
        if self.settings.orientation == "locked":
            return Pose(position, self._robot_anchor.orientation_wxyz)
        turn = q_mul(device.orientation_wxyz, q_conj(anchor.orientation_wxyz))  # device frame
        turn_base = q_mul(q_mul(self._frame, turn), q_conj(self._frame))
        return Pose(position, q_normalized(q_mul(turn_base, self._robot_anchor.orientation_wxyz)))

    def to_device(self, force_robot: Vec3) -> Vec3:
        """A robot-side force or torque (base frame) as rendered on the hand (device frame)."""
        if self.absolute:
            return force_robot
        return scale(rotate(q_conj(self._frame), force_robot), self.settings.force_scale)

    def robot_mm(self, device_displacement_m: Vec3) -> Vec3:
        """A device displacement (m) as the target's displacement in the base frame (mm)."""
        if self.absolute:
            return scale(device_displacement_m, MM_PER_M)
        return scale(rotate(self._frame, device_displacement_m), self._k)
