"""Helpers for tests that use real Zenoh sessions on loopback (explicit endpoints, no multicast)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

import zenoh

from pdqik.common.processes import free_loopback_port
from pdqik.proto.transport import TransportOptions, open_from_options

T = TypeVar("T")


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    return free_loopback_port()


def endpoint(port: int) -> str:
    """The loopback endpoint of ``port``."""
    return f"tcp/127.0.0.1:{port}"


def listening_session(port: int) -> zenoh.Session:
    """A peer session listening on 127.0.0.1:port, multicast scouting off."""
    return open_from_options(TransportOptions(role="server", listen=(endpoint(port),)))


def connecting_session(port: int) -> zenoh.Session:
    """A peer session connected to 127.0.0.1:port, multicast scouting off."""
    return open_from_options(TransportOptions(role="client", connect=(endpoint(port),)))


def wait_for(
    probe: Callable[[], T | None], timeout_s: float = 5.0, interval_s: float = 0.002, attempts: int = 100_000
) -> T | None:
    """Calls ``probe`` until it returns something truthy; bounded in time and count."""
    deadline = time.monotonic() + timeout_s
    for _ in range(attempts):
        value = probe()
        if value:
            return value
        if time.monotonic() >= deadline:
            return None
        time.sleep(interval_s)
    return None


def drain(handler, timeout_s: float = 0.0, limit: int = 100_000) -> list:
    """Everything a FIFO handler (subscriber/queryable) holds, waiting up to timeout_s for a first item."""
    out = []
    first = wait_for(handler.try_recv, timeout_s) if timeout_s > 0 else handler.try_recv()
    if first is None:
        return out
    out.append(first)
    for _ in range(limit):
        item = handler.try_recv()
        if item is None:
            break
        out.append(item)
    return out


def delivered_barrier(sender: zenoh.Session, receiver: zenoh.Session, timeout_s: float = 60.0) -> None:
    """Returns once everything ``sender`` put or queried before this call has reached
    ``receiver``: a marker put on the same link (same priority, so in order) has arrived.

    Use it instead of a sleep "until the messages are there", which holds only on a fast machine.

    Raises:
        AssertionError: the marker did not arrive within timeout_s.
    """
    key = f"pdqik-test/barrier/{time.monotonic_ns()}"
    sub = receiver.declare_subscriber(key, zenoh.handlers.FifoChannel(16))
    pub = sender.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
    try:
        matched = wait_for(lambda: pub.matching_status.matching, timeout_s)
        assert matched, "the barrier's subscriber never matched"
        deadline = time.monotonic() + timeout_s
        for _ in range(100_000):
            pub.put(b"barrier")
            if wait_for(sub.try_recv, min(0.5, max(0.0, deadline - time.monotonic()))) is not None:
                return
            if time.monotonic() >= deadline:
                break
        raise AssertionError(f"the barrier did not arrive within {timeout_s:g} s")
    finally:
        pub.undeclare()
        sub.undeclare()
