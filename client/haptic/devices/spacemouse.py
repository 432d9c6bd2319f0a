"""A 3Dconnexion SpaceMouse (optional extra ``spacemouse``) as a velocity device: its deflection
moves a software position inside a sphere, its twist turns the orientation; button 0 is the
clutch (held). It has no actuators: the force is computed and reported, not felt.

It has not met hardware here: its code is tested against a stand-in for pyspacemouse's
documented API (``open()``, ``read()`` with x, y, z, roll, pitch, yaw in [-1, 1] and
``buttons``; 1.x returns True and reads at module level, 2.x returns a device object).
"""

from __future__ import annotations

import math

from pdqik.client.haptic.devices.model import DeviceError, DeviceInfo, DeviceState, HapticDevice
from pdqik.client.haptic.rotation import IDENTITY, Quat, Vec3, add, clipped, q_mul, q_normalized, scale

#: Handle speed at full deflection, m/s, and turn rate at full twist, rad/s.
FULL_SPEED_M_S = 0.05
FULL_TURN_RAD_S = 1.0
WORKSPACE_RADIUS_M = 0.08


def _load():
    try:
        import pyspacemouse  # optional extra
    except ImportError:
        raise DeviceError(
            "the spacemouse back-end needs the optional package pyspacemouse: install it with "
            "pip install '.[spacemouse]' (in the pdqik checkout), or pick another --device"
        ) from None
    except Exception as exc:  # its HID layer loads libhidapi on import: OSError, cffi errors
        raise DeviceError(
            f"the spacemouse back-end could not load the HID library libhidapi ({exc}); install it "
            "(Debian/Ubuntu: apt-get install libhidapi-hidraw0) or pick another --device"
        ) from None
    return pyspacemouse


class SpaceMouseDevice(HapticDevice):
    """A SpaceMouse: position and orientation integrated from its deflection."""

    info = DeviceInfo(
        name="spacemouse",
        workspace_radius_m=WORKSPACE_RADIUS_M,
        buttons=2,
        clutch="hold",
        virtual_position=True,
    )

    def __init__(self) -> None:
        super().__init__()
        module = _load()
        try:
            handle = module.open()
        except Exception as exc:  # 2.x raises when no device answers
            raise DeviceError(
                f"no SpaceMouse found ({exc}); plug it in, give your user access to its HID node "
                "(a udev rule) or pick another --device"
            ) from None
        if not handle:
            raise DeviceError(
                "no SpaceMouse found (pyspacemouse.open() found none); plug it in, give your user "
                "access to its HID node (a udev rule) or pick another --device"
            )
        self._mouse = module if handle is True else handle  # 1.x: module-level read()
        self._pos: Vec3 = (0.0, 0.0, 0.0)
        self._orient: Quat = IDENTITY
        self._last_t = 0.0

    def read(self, t_s: float) -> DeviceState | None:
        state = self._mouse.read()
        dt, self._last_t = max(0.0, t_s - self._last_t), t_s
        step = scale((float(state.x), float(state.y), float(state.z)), FULL_SPEED_M_S * dt)
        self._pos = clipped(add(self._pos, step), WORKSPACE_RADIUS_M)
        turn = scale((float(state.roll), float(state.pitch), float(state.yaw)), FULL_TURN_RAD_S * dt)
        self._orient = q_normalized(q_mul(_small_rotation(turn), self._orient))
        buttons = tuple(bool(b) for b in getattr(state, "buttons", ()))
        return DeviceState(self._pos, self._orient, buttons)

    def recentre(self) -> None:
        self._pos, self._orient = (0.0, 0.0, 0.0), IDENTITY

    def close(self) -> None:
        self._mouse.close()


def _small_rotation(v: Vec3) -> Quat:
    """The rotation by the rotation vector v, rad."""
    angle = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if angle < 1e-12:
        return IDENTITY
    s = math.sin(angle / 2.0) / angle
    return (math.cos(angle / 2.0), v[0] * s, v[1] * s, v[2] * s)
