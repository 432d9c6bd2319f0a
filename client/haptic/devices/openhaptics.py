"""A 3D Systems Touch / Touch X (OpenHaptics) through ``pyOpenHaptics`` (optional extra
``openhaptics``; the OpenHaptics SDK's libHD and the device driver must be installed).

OpenHaptics runs its own 1 kHz servo thread: a callback there reads the handle's transform and
buttons into a snapshot and renders the latest force this loop wrote. OpenHaptics speaks mm and
N; the snapshot is converted to metres here, once. Button 1 (the front stylus button) is the
clutch (held). The Touch has no torque.

It has not met hardware here: tests/client/haptic/test_openhaptics.py runs this code against a
stand-in package with pyOpenHaptics' documented API (``hd.get_transform()`` a column-major
4 x 4 whose [3][0..2] is the position in mm, ``hd.get_buttons()`` a bit mask,
``hd.set_force([fx, fy, fz])`` in N, the ``hd_callback`` decorator and
``hd_device.HapticDevice(callback, device_name, scheduler_type)`` with ``close()``).
"""

from __future__ import annotations

from pdqik.client.haptic.devices.model import MM_PER_M, DeviceError, DeviceInfo, DeviceState, HapticDevice
from pdqik.client.haptic.rotation import ZERO3, Vec3, from_matrix

#: The Touch's reach from its centre, m (160 x 120 x 70 mm workspace), force N, damping N s/m.
WORKSPACE_RADIUS_M = 0.06
MAX_FORCE_N = 3.0
MAX_DAMPING_N_S_PER_M = 2.0
#: HD_BAD_HANDLE of the HD API: the handle of a device that did not initialise.
BAD_HANDLE = 0xFFFFFFFF


def _load():
    try:
        from pyOpenHaptics import hd, hd_callback, hd_device  # optional extra
    except ImportError:
        raise DeviceError(
            "the openhaptics back-end needs the optional package pyOpenHaptics: install it with "
            "pip install '.[openhaptics]' (in the pdqik checkout), or pick another --device"
        ) from None
    except OSError as exc:  # pyOpenHaptics loads libHD.so when imported
        raise DeviceError(
            f"the openhaptics back-end could not load the OpenHaptics library libHD ({exc}); install "
            "the OpenHaptics SDK and the Touch driver, or pick another --device"
        ) from None
    return hd, hd_callback.hd_callback, hd_device.HapticDevice


class OpenHapticsDevice(HapticDevice):
    """A Touch device, read and driven from OpenHaptics' servo thread.

    Args:
        device_name: The OpenHaptics device name ("Default Device" unless configured).
    """

    info = DeviceInfo(
        name="openhaptics",
        workspace_radius_m=WORKSPACE_RADIUS_M,
        max_force_n=MAX_FORCE_N,
        max_damping_n_s_per_m=MAX_DAMPING_N_S_PER_M,
        buttons=2,
        clutch="hold",
    )

    def __init__(self, device_name: str = "Default Device") -> None:
        super().__init__()
        hd, hd_callback, device_class = _load()
        self._hd = hd
        self._force: Vec3 = ZERO3
        self._snapshot: DeviceState | None = None

        def servo() -> None:  # OpenHaptics' servo thread, 1 kHz: read, render
            self._snapshot = _state(hd.get_transform(), hd.get_buttons())
            hd.set_force(list(self._force))

        self._servo = hd_callback(servo)  # kept: the C side holds only a pointer to it
        try:
            self._device = device_class(callback=self._servo, device_name=device_name, scheduler_type="async")
        except Exception as exc:
            raise DeviceError(
                f"OpenHaptics could not start device {device_name!r} ({exc}); check its driver and "
                "cable (Touch Setup), or pick another --device"
            ) from None
        if getattr(self._device, "id", None) in (None, BAD_HANDLE):
            raise DeviceError(
                f"no OpenHaptics device {device_name!r} found; plug it in, check it in Touch Setup, "
                "or pick another --device"
            )

    def read(self, t_s: float) -> DeviceState | None:
        snapshot = self._snapshot
        if snapshot is None:  # the servo thread has not run yet: hold at the centre
            return DeviceState(ZERO3)
        return snapshot

    def _apply(self, force_n: Vec3, torque_nm: Vec3) -> None:
        self._force = force_n  # rendered by the next servo tick

    def close(self) -> None:
        self._force = ZERO3
        self._device.close()


def _state(transform, buttons: int) -> DeviceState:
    """A device state from OpenHaptics' column-major transform (mm) and button mask."""
    position = (transform[3][0] / MM_PER_M, transform[3][1] / MM_PER_M, transform[3][2] / MM_PER_M)
    rows = [[transform[j][i] for j in range(3)] for i in range(3)]
    return DeviceState(position, from_matrix(rows), (bool(buttons & 1), bool(buttons & 2)))
