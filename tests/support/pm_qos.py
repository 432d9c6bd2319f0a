"""Whether this machine lets a process hold a PM QoS request (for tests that check the grant)."""

from __future__ import annotations

from pdqik.server.runtime.idle_latency import DEVICE


def device_writable() -> bool:
    """True when this process can open the PM QoS device for writing (root in a container may not)."""
    try:
        with open(DEVICE, "wb", buffering=0):
            return True
    except OSError:
        return False
