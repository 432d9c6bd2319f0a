"""Haptic-device back-ends behind one device model (model.py: SI units, buttons, force and
torque), one module each:

    path            plays one of the paper's paths (the demo's default)
    replay          poses from a CSV or JSON Lines file, at its own time stamps
    null            holds the straight robot's tip pose
    keyboard        a terminal's arrow keys, with a clutch key
    simulated       a simulated device held by a simulated hand (tests, benchmarks)
    spacemouse      a 3Dconnexion SpaceMouse (optional extra)
    forcedimension  a Force Dimension device (optional extra forcedimension-core + the SDK)
    openhaptics     a 3D Systems Touch (optional extra pyOpenHaptics + the SDK)

The vendor back-ends import their package only when opened.
"""

from __future__ import annotations

from pdqik.client.haptic.devices.model import (
    DeviceError,
    DeviceInfo,
    DeviceState,
    HapticDevice,
)
from pdqik.client.haptic.devices.null import NullDevice
from pdqik.client.haptic.devices.path import PathDevice
from pdqik.client.haptic.devices.replay import REPLAY_FIELDS, ReplayDevice

BACKENDS = (
    "path",
    "replay",
    "null",
    "keyboard",
    "simulated",
    "spacemouse",
    "forcedimension",
    "openhaptics",
)

__all__ = [
    "BACKENDS",
    "REPLAY_FIELDS",
    "DeviceError",
    "DeviceInfo",
    "DeviceState",
    "HapticDevice",
    "NullDevice",
    "PathDevice",
    "ReplayDevice",
]
