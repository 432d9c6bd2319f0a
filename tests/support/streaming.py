"""Streams for tests that check every target's fate: at most a few targets unanswered at a time,
so that no queue on the way can overflow, on a fast or a loaded machine.

A target publisher declared with congestion control DROP (as RobotClient's is, by contract)
loses a target when its transmit queue is full, and that queue fills whenever the machine holds
the transmit thread up for a few milliseconds: "none lost" of an open-loop 1 kHz stream is a
statement about the machine's load. With at most WINDOW targets in flight no queue between the
client and the server and back (the client's, a router's, the server's, 16 batches each) ever
holds more than WINDOW of this stream's messages, so every target gets its fate and "lost" is
0 on any machine; a target the server did not answer is then the server's fault.
"""

from __future__ import annotations

import time
from collections.abc import Iterable

from pdqik.client.connection import RobotClient
from pdqik.proto.pose import Pose

#: Targets of one client unanswered at a time, at most (several clients of one session: their
#: sum stays well below a transmit queue's 16 batches).
WINDOW = 4
#: The most a stream waits for room in its window, s (a bound far beyond any stall of a working
#: machine; reaching it means targets went missing).
ROOM_TIMEOUT_S = 60.0


def in_flight(client: RobotClient) -> int:
    """Targets of ``client`` sent and not yet answered, superseded or rejected."""
    return client.accounting()["lost"]


def wait_in_flight_below(clients: list[RobotClient], window: int, timeout_s: float = ROOM_TIMEOUT_S) -> None:
    """Waits until each client has fewer than ``window`` targets in flight (bounded).

    Raises:
        AssertionError: still ``window`` or more after timeout_s (named per client).
    """
    deadline = time.monotonic() + timeout_s
    for _ in range(10_000_000):
        busy = [c for c in clients if in_flight(c) >= window]
        if not busy:
            return
        if time.monotonic() >= deadline:
            break
        time.sleep(0.0005)
    raise AssertionError(
        f"targets without a fate after {timeout_s:g} s: "
        + ", ".join(f"{c.client_id}: {c.accounting()}" for c in busy)
    )


def stream_windowed(
    clients: list[RobotClient],
    poses: Iterable[list[Pose]],
    window: int = WINDOW,
    period_s: float = 0.001,
) -> None:
    """Sends ``poses`` (one pose per client per step) about every ``period_s``, each client
    with at most ``window`` targets in flight, then waits until every target has its fate."""
    for step in poses:
        wait_in_flight_below(clients, window)
        for client, pose in zip(clients, step, strict=True):
            client.send_target(pose)
        time.sleep(period_s)
    wait_in_flight_below(clients, 1)
