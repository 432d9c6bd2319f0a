"""Helpers for tests that use real Zenoh sessions on loopback (explicit endpoints, no multicast)."""

from __future__ import annotations

import time

import zenoh

from pdqik.common.polling import wait_for
from pdqik.common.processes import free_loopback_port
from pdqik.proto.transport import TransportOptions, open_from_options

__all__ = ["connecting_session", "drain", "endpoint", "free_port", "listening_session", "wait_for"]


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
