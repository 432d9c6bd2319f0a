"""The device model: what every haptic back-end reports and accepts, in SI units.

A device reports its handle's pose in its own frame, relative to the centre of its workspace:
position in metres, orientation as a unit quaternion, and its buttons; it renders a force in
newtons and, where it has an active wrist, a torque in newton metres. The mapping
(haptic/mapping.py) converts these once into the contract's units (mm) and the robot's frame.

Scripted sources (the paper's paths, replay files, the null device) are *absolute*: their
positions already are tip targets in the robot's base frame (in metres at this boundary), so
they need no homing and no anchor.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Literal

from pdqik.client.errors import ClientError
from pdqik.client.haptic.rotation import IDENTITY, ZERO3, Quat, Vec3
from pdqik.proto.pose import Pose

#: The one conversion between the device boundary (SI) and the contract (mm).
MM_PER_M = 1000.0
#: How the clutch button works: held down (a pedal), each press toggles, or no clutch.
ClutchMode = Literal["hold", "toggle", "none"]


class DeviceError(ClientError):
    """A device back-end cannot start or failed: a missing package or SDK, no device, an
    unreadable file. The message names the back-end and what to do."""


@dataclass(frozen=True)
class DeviceInfo:
    """What a device can do.

    Attributes:
        name: The back-end's name (``--device``).
        workspace_radius_m: How far the handle reaches from its centre, m.
        max_force_n: The largest force it renders, N (0: no actuators).
        max_torque_nm: The largest torque it renders, N m (0: no active wrist).
        max_damping_n_s_per_m: The largest viscous damping it renders stably, N s/m (caps the
            passivity controller; 0: none).
        buttons: How many buttons it has.
        clutch: How its clutch button works by default.
        absolute: Its poses are tip targets in the robot's base frame already (scripted sources).
        virtual_position: Its position is integrated in software (keyboard, SpaceMouse): homing
            re-centres it instead of driving the handle.
    """

    name: str
    workspace_radius_m: float
    max_force_n: float = 0.0
    max_torque_nm: float = 0.0
    max_damping_n_s_per_m: float = 0.0
    buttons: int = 0
    clutch: ClutchMode = "none"
    absolute: bool = False
    virtual_position: bool = False

    @property
    def renders_force(self) -> bool:
        """True when the device has actuators."""
        return self.max_force_n > 0.0


@dataclass(frozen=True, slots=True)
class DeviceState:
    """One reading of the device.

    Attributes:
        position_m: The handle's position in the device frame, from its workspace centre, m.
        orientation_wxyz: Its orientation, unit quaternion (w, x, y, z).
        buttons: Pressed (True) per button.
    """

    position_m: Vec3
    orientation_wxyz: Quat = IDENTITY
    buttons: tuple[bool, ...] = ()

    def pressed(self, index: int) -> bool:
        """True when button ``index`` exists and is pressed."""
        return 0 <= index < len(self.buttons) and self.buttons[index]


class HapticDevice(ABC):
    """One haptic device: where the handle is, and the force (and torque) to render.

    Attributes:
        info: What the device can do.
        last_force_n: The last force written, N (device frame).
        last_torque_nm: The last torque written, N m.
    """

    info: DeviceInfo

    def __init__(self) -> None:
        self.last_force_n: Vec3 = ZERO3
        self.last_torque_nm: Vec3 = ZERO3

    @property
    def name(self) -> str:
        """The back-end's name."""
        return self.info.name

    @abstractmethod
    def read(self, t_s: float) -> DeviceState | None:
        """The device's state at t_s seconds since the loop started, or None when it finished."""

    def write(self, force_n: Vec3, torque_nm: Vec3 = ZERO3) -> None:
        """Renders a force (N) and torque (N m) in the device frame; back-ends without
        actuators only record them."""
        self.last_force_n, self.last_torque_nm = force_n, torque_nm
        self._apply(force_n, torque_nm)

    def _apply(self, force_n: Vec3, torque_nm: Vec3) -> None:  # noqa: B027 - optional hook
        """Sends the force to the hardware (nothing for devices without actuators)."""

    def recentre(self) -> None:  # noqa: B027 - optional hook
        """Puts a software-integrated position back at the workspace centre (homing)."""

    def close(self) -> None:  # noqa: B027 - a device that holds nothing needs no close
        """Releases the device (zero force first, where it renders any)."""


def state_of_pose(pose: Pose) -> DeviceState:
    """An absolute device's state for a tip pose in the base frame (mm to m)."""
    x, y, z = pose.position_mm
    return DeviceState((x / MM_PER_M, y / MM_PER_M, z / MM_PER_M), pose.orientation_wxyz)
