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


def unresolved_since(client: RobotClient, first: int) -> list[int]:
    """The sequences from ``first`` on that ``client`` sent and that have no fate yet."""
    return [q for q in client.ledger.unresolved() if q >= first]


def wait_in_flight_below(
    clients: list[RobotClient], firsts: list[int], window: int, timeout_s: float = ROOM_TIMEOUT_S
) -> None:
    """Waits until each client has fewer than ``window`` of its targets from ``firsts`` on in
    flight (bounded).

    Raises:
        AssertionError: still ``window`` or more after timeout_s (named per client).
    """
    deadline = time.monotonic() + timeout_s
    pairs = list(zip(clients, firsts, strict=True))
    for _ in range(10_000_000):
        busy = [(c, f) for c, f in pairs if len(unresolved_since(c, f)) >= window]
        if not busy:
            return
        if time.monotonic() >= deadline:
            break
        time.sleep(0.0005)
    raise AssertionError(
        f"targets without a fate after {timeout_s:g} s: "
        + ", ".join(f"{c.client_id}: {unresolved_since(c, f)[:20]} of {c.accounting()}" for c, f in busy)
    )


def stream_windowed(
    clients: list[RobotClient],
    poses: Iterable[list[Pose]],
    window: int = WINDOW,
    period_s: float = 0.001,
) -> list[int]:
    """Sends ``poses`` (one pose per client per step) about every ``period_s``, each client with
    at most ``window`` of these targets in flight, then waits until every one has its fate.

    Returns:
        Each client's first sequence of this stream (what it sent before, an approach's open-loop
        targets for instance, is not waited for).
    """
    firsts = [c.last_sequence + 1 for c in clients]
    for step in poses:
        wait_in_flight_below(clients, firsts, window)
        for client, pose in zip(clients, step, strict=True):
            client.send_target(pose)
        time.sleep(period_s)
    wait_in_flight_below(clients, firsts, 1)
    return firsts
