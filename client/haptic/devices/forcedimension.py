"""A Force Dimension device (omega.x, sigma.x, lambda.x, delta.x, Novint Falcon) through the
vendor SDK's Python bindings, ``forcedimension-core`` (optional extra ``forcedimension``; the
SDK's libdhd must be installed). SI units throughout, as the SDK's: position m, force N,
torque N m. Button 0 (the centre button, or the gripper emulated as one) is the clutch (held).

It has not met hardware here: tests/client/haptic/test_forcedimension.py runs this code against
a stand-in module with the documented API of ``forcedimension_core.dhd`` (open, close,
errorGetLastStr, getSystemName, hasActiveWrist, enableForce, getPosition(out, ID),
getOrientationFrame(out, ID), getButtonMask(ID), setForceAndTorque(f, t, ID)).
"""

from __future__ import annotations

from pdqik.client.haptic.devices.model import DeviceError, DeviceInfo, DeviceState, HapticDevice
from pdqik.client.haptic.rotation import Vec3, from_matrix

#: A conservative default for the devices of the family: reach from the centre, m; force, N;
#: damping, N s/m; torque of an active wrist, N m.
WORKSPACE_RADIUS_M = 0.08
MAX_FORCE_N = 8.0
MAX_DAMPING_N_S_PER_M = 10.0
MAX_TORQUE_NM = 0.1
BUTTONS = 16


def _load():
    try:
        from forcedimension_core import dhd  # optional extra
    except ImportError:
        raise DeviceError(
            "the forcedimension back-end needs the optional package forcedimension-core: install "
            "it with pip install '.[forcedimension]' (in the pdqik checkout), or pick another --device"
        ) from None
    except Exception as exc:  # the bindings load libdhd on import and fail without it
        raise DeviceError(
            f"the forcedimension back-end could not load the Force Dimension SDK ({type(exc).__name__}: "
            f"{exc}); install the SDK (libdhd) and set FORCEDIM_SDK to its folder, or pick another --device"
        ) from None
    return dhd


class ForceDimensionDevice(HapticDevice):
    """The first Force Dimension device found, force enabled."""

    def __init__(self) -> None:
        super().__init__()
        dhd = self._dhd = _load()
        device_id = dhd.open()
        if device_id < 0:
            raise DeviceError(
                f"no Force Dimension device found ({dhd.errorGetLastStr()}); plug it in and switch it "
                "on, check that no other program holds it, or pick another --device"
            )
        self._id = device_id
        wrist = bool(dhd.hasActiveWrist(device_id))
        self.info = DeviceInfo(
            name=f"forcedimension ({dhd.getSystemName(device_id) or 'unknown model'})",
            workspace_radius_m=WORKSPACE_RADIUS_M,
            max_force_n=MAX_FORCE_N,
            max_torque_nm=MAX_TORQUE_NM if wrist else 0.0,
            max_damping_n_s_per_m=MAX_DAMPING_N_S_PER_M,
            buttons=BUTTONS,
            clutch="hold",
        )
        self._pos = [0.0, 0.0, 0.0]
        self._frame = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
        self._check(dhd.enableForce(True, device_id), "enableForce")

    def _check(self, code: int, what: str) -> None:
        if code < 0:
            raise DeviceError(
                f"the Force Dimension device failed in {what}: {self._dhd.errorGetLastStr()}; check "
                "its cable and power"
            )

    def read(self, t_s: float) -> DeviceState | None:
        dhd, device_id = self._dhd, self._id
        self._check(dhd.getPosition(self._pos, device_id), "getPosition")
        self._check(dhd.getOrientationFrame(self._frame, device_id), "getOrientationFrame")
        mask = dhd.getButtonMask(device_id)
        buttons = tuple(bool(mask >> i & 1) for i in range(BUTTONS))
        pos = self._pos
        return DeviceState((pos[0], pos[1], pos[2]), from_matrix(self._frame), buttons)

    def _apply(self, force_n: Vec3, torque_nm: Vec3) -> None:
        self._check(self._dhd.setForceAndTorque(force_n, torque_nm, self._id), "setForceAndTorque")

    def close(self) -> None:
        self._dhd.setForceAndTorque((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), self._id)
        self._dhd.close(self._id)
