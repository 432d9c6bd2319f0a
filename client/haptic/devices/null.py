"""The null device: holds one tip pose (by default the straight robot's tip)."""

from __future__ import annotations

from pdqik.client.haptic.devices.model import DeviceInfo, DeviceState, HapticDevice, state_of_pose
from pdqik.proto.pose import Pose


class NullDevice(HapticDevice):
    """Holds one pose: an absolute source without actuators."""

    info = DeviceInfo(name="null", workspace_radius_m=0.0, absolute=True)

    def __init__(self, pose: Pose) -> None:
        super().__init__()
        self._state = state_of_pose(pose)

    def read(self, t_s: float) -> DeviceState | None:
        return self._state
