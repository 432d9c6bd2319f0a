"""The Force Dimension back-end against a stand-in for forcedimension_core.dhd's documented API
(open, close, errorGetLastStr, getSystemName, hasActiveWrist, enableForce, getPosition(out, ID),
getOrientationFrame(out, ID), getButtonMask(ID), setForceAndTorque(f, t, ID)): no hardware here."""

from __future__ import annotations

import sys
import types

import pytest

from pdqik.client.haptic.devices.forcedimension import ForceDimensionDevice
from pdqik.client.haptic.devices.model import DeviceError


class StandInDhd:
    """What the documented calls return: 0 on success, -1 on failure, outputs in ``out``."""

    def __init__(self, device_id: int = 0) -> None:
        self.device_id = device_id
        self.position = [0.01, -0.02, 0.03]  # m
        self.frame = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]  # 90 deg about z
        self.mask = 0b10
        self.forces: list[tuple] = []
        self.closed = self.fail_position = False

    def open(self) -> int:
        return self.device_id

    def errorGetLastStr(self) -> str:
        return "no device found"

    def getSystemName(self, ID: int = -1) -> str:
        return "omega.6"

    def hasActiveWrist(self, ID: int = -1) -> bool:
        return True

    def enableForce(self, enable: bool, ID: int = -1) -> int:
        return 0

    def getPosition(self, out, ID: int = -1) -> int:
        if self.fail_position:
            return -1
        out[0], out[1], out[2] = self.position
        return 0

    def getOrientationFrame(self, out, ID: int = -1) -> int:
        for i in range(3):
            out[i][0], out[i][1], out[i][2] = self.frame[i]
        return 0

    def getButtonMask(self, ID: int = -1) -> int:
        return self.mask

    def setForceAndTorque(self, f, t, ID: int = -1) -> int:
        self.forces.append((tuple(f), tuple(t)))
        return 0

    def close(self, ID: int = -1) -> int:
        self.closed = True
        return 0


def _install(monkeypatch, dhd: StandInDhd) -> None:
    package = types.ModuleType("forcedimension_core")
    package.dhd = dhd  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "forcedimension_core", package)
    monkeypatch.setitem(sys.modules, "forcedimension_core.dhd", dhd)


def test_without_the_package_the_back_end_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "forcedimension_core", None)  # import fails
    with pytest.raises(DeviceError, match=r"needs the optional package forcedimension-core: install"):
        ForceDimensionDevice()


def test_without_the_sdk_the_back_end_names_it(monkeypatch, tmp_path):
    # the real bindings bind libdhd's symbols while dhd is imported: without the SDK their
    # loader returns None and the first binding fails so
    dhd = tmp_path / "forcedimension_core" / "dhd"
    dhd.mkdir(parents=True)
    (dhd.parent / "__init__.py").write_text("from forcedimension_core import dhd\n")
    (dhd / "__init__.py").write_text(
        "_libdhd = None\n_libdhd.dhdErrorGetLast.argtypes = []\n"  # AttributeError on None
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    for name in ("forcedimension_core", "forcedimension_core.dhd"):
        monkeypatch.delitem(sys.modules, name, raising=False)
    with pytest.raises(DeviceError, match=r"could not load the Force Dimension SDK .*libdhd"):
        ForceDimensionDevice()


def test_without_a_device_the_back_end_names_the_sdks_reason(monkeypatch):
    _install(monkeypatch, StandInDhd(device_id=-1))
    with pytest.raises(DeviceError, match=r"no Force Dimension device found \(no device found\); plug it in"):
        ForceDimensionDevice()


def test_it_reads_si_units_orientation_and_buttons_and_renders_force_and_torque(monkeypatch):
    dhd = StandInDhd()
    _install(monkeypatch, dhd)
    dev = ForceDimensionDevice()
    assert dev.info.name == "forcedimension (omega.6)" and dev.info.max_torque_nm > 0.0
    state = dev.read(0.0)
    assert state is not None
    assert state.position_m == pytest.approx((0.01, -0.02, 0.03))
    assert state.orientation_wxyz == pytest.approx((2**-0.5, 0.0, 0.0, 2**-0.5))
    assert state.pressed(1) and not state.pressed(0)
    dev.write((1.0, 0.0, -0.5), (0.0, 0.01, 0.0))
    assert dhd.forces[-1] == ((1.0, 0.0, -0.5), (0.0, 0.01, 0.0))
    dev.close()
    assert dhd.forces[-1] == ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)) and dhd.closed


def test_a_failing_device_is_a_named_error(monkeypatch):
    dhd = StandInDhd()
    _install(monkeypatch, dhd)
    dev = ForceDimensionDevice()
    dhd.fail_position = True
    with pytest.raises(DeviceError, match=r"failed in getPosition: no device found; check its cable"):
        dev.read(0.0)
