"""The PM QoS request: parsed, held while asked, refused with the reason, released on close."""

from __future__ import annotations

import struct

import pytest

from pdqik.server.runtime.errors import ServerOptionsError
from pdqik.server.runtime.idle_latency import DEVICE, IdleLatencyRequest, parse_idle_latency

from pm_qos import device_writable


def test_off_and_whole_microseconds_parse_and_anything_else_is_refused():
    assert parse_idle_latency("off") is None and parse_idle_latency(" OFF ") is None
    assert parse_idle_latency("0") == 0 and parse_idle_latency("50") == 50
    for bad in ("-1", "1.5", "fast", "2000000001"):
        with pytest.raises(ServerOptionsError, match=rf"idle latency '{bad}' is not 'off'"):
            parse_idle_latency(bad)


def test_not_asking_holds_nothing():
    with IdleLatencyRequest(None) as req:
        assert req.report.requested_us is None and not req.report.granted
        assert req.report.summary() == "idle latency not requested"


def test_a_device_that_cannot_be_opened_is_reported_not_raised(tmp_path):
    missing = tmp_path / "no" / "cpu_dma_latency"
    with IdleLatencyRequest(0, device=missing) as req:
        assert not req.report.granted and str(missing) in req.report.error
        assert "refused" in req.report.summary()


def _kernel_limit_us() -> int:
    with open(DEVICE, "rb", buffering=0) as f:
        return struct.unpack("<i", f.read(4))[0]


def test_the_request_holds_the_kernels_limit_where_permitted():
    with IdleLatencyRequest(0) as req:
        if not DEVICE.exists():  # a kernel without PM QoS: refused, and it says where it looked
            assert not req.report.granted and str(DEVICE) in req.report.error
        elif device_writable():
            assert req.report.granted and req.report.error == ""
            assert _kernel_limit_us() == 0  # the kernel takes the smallest request
        else:
            assert not req.report.granted and "PermissionError" in req.report.error
    assert req._file is None  # released
