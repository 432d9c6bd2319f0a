"""The OpenHaptics back-end against a stand-in for pyOpenHaptics' documented API: hd
(get_transform: column-major 4 x 4, position in mm at [3][0..2]; get_buttons: a bit mask;
set_force([fx, fy, fz]) in N), hd_callback.hd_callback (wraps the servo callback) and
hd_device.HapticDevice(callback, device_name, scheduler_type) with close(), whose scheduler calls
the callback from its own thread. No hardware here."""

from __future__ import annotations

import sys
import threading
import types

import pytest

from pdqik.client.haptic.devices.model import DeviceError
from pdqik.client.haptic.devices.openhaptics import BAD_HANDLE, OpenHapticsDevice
from pdqik.common.polling import wait_for


class Touch:
    """The stand-in's device: a transform, buttons, the last force set."""

    def __init__(self) -> None:
        t = [[0.0] * 4 for _ in range(4)]
        t[0][0] = t[1][1] = t[2][2] = t[3][3] = 1.0
        t[3][0], t[3][1], t[3][2] = 12.0, -4.0, 30.0  # mm
        self.transform = t
        self.buttons = 0b01
        self.force = [0.0, 0.0, 0.0]


def _install(monkeypatch, touch: Touch, handle: int = 1) -> None:
    hd = types.ModuleType("pyOpenHaptics.hd")
    hd.get_transform = lambda: touch.transform  # type: ignore[attr-defined]
    hd.get_buttons = lambda: touch.buttons  # type: ignore[attr-defined]

    def set_force(feedback):
        touch.force = list(feedback)

    hd.set_force = set_force  # type: ignore[attr-defined]
    callback = types.ModuleType("pyOpenHaptics.hd_callback")
    callback.hd_callback = lambda fn: fn  # type: ignore[attr-defined]
    device = types.ModuleType("pyOpenHaptics.hd_device")

    class HapticDevice:
        def __init__(self, callback, device_name="Default Device", scheduler_type="async"):
            self.id = handle
            self._stop = threading.Event()
            self._servo = threading.Thread(target=self._run, args=(callback,), daemon=True)
            self._servo.start()

        def _run(self, callback):
            while not self._stop.wait(0.001):  # OpenHaptics' 1 kHz servo thread
                callback()

        def close(self):
            self._stop.set()
            self._servo.join(1.0)

    device.HapticDevice = HapticDevice  # type: ignore[attr-defined]
    package = types.ModuleType("pyOpenHaptics")
    for name, module in (("hd", hd), ("hd_callback", callback), ("hd_device", device)):
        setattr(package, name, module)
        monkeypatch.setitem(sys.modules, f"pyOpenHaptics.{name}", module)
    monkeypatch.setitem(sys.modules, "pyOpenHaptics", package)


def _wait(predicate, timeout_s: float = 2.0) -> bool:
    return wait_for(predicate, timeout_s, 0.002) is not None


def test_without_the_package_the_back_end_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyOpenHaptics", None)
    with pytest.raises(DeviceError, match=r"needs the optional package pyOpenHaptics: install it"):
        OpenHapticsDevice()


def test_without_the_sdk_the_back_end_names_libhd(monkeypatch):
    def fail(name, *args, **kwargs):
        if name.startswith("pyOpenHaptics"):
            raise OSError("libHD.so: cannot open shared object file: No such file or directory")
        return real_import(name, *args, **kwargs)

    import builtins

    real_import = builtins.__import__
    monkeypatch.delitem(sys.modules, "pyOpenHaptics", raising=False)
    monkeypatch.setattr(builtins, "__import__", fail)
    with pytest.raises(DeviceError, match=r"could not load the OpenHaptics library libHD \(libHD.so"):
        OpenHapticsDevice()


def test_without_a_device_the_back_end_says_so(monkeypatch):
    _install(monkeypatch, Touch(), handle=BAD_HANDLE)
    with pytest.raises(DeviceError, match=r"no OpenHaptics device 'Default Device' found; plug it in"):
        OpenHapticsDevice()


def test_the_servo_thread_reads_the_touch_in_metres_and_renders_the_loops_force(monkeypatch):
    touch = Touch()
    _install(monkeypatch, touch)
    dev = OpenHapticsDevice()
    try:
        assert _wait(lambda: dev.read(0.0).position_m != (0.0, 0.0, 0.0))  # type: ignore[union-attr]
        state = dev.read(0.0)
        assert state is not None
        assert state.position_m == pytest.approx((0.012, -0.004, 0.030))
        assert state.pressed(0) and not state.pressed(1)
        dev.write((0.5, 0.0, -0.25))
        assert _wait(lambda: touch.force == [0.5, 0.0, -0.25])
    finally:
        dev.close()
