"""Clock handling on the client: round trips and one-way estimates from echoed times.

Every Solution echoes the target's sequence number and client send time and adds the server's
receive and send times (server monotonic clock, another epoch unless on the same host). With
t0 = client send, t1 = server receive, t2 = server send, t3 = client receive:

    round trip      = t3 - t0
    server time     = t2 - t1                     (same clock: exact)
    network time    = round trip - server time    (both legs together)
    clock offset    = ((t1 - t0) + (t2 - t3)) / 2 (server minus client, NTP's estimate)
    uplink  ~ t1 - t0 - offset, downlink ~ t3 - t2 + offset   (split evenly around the offset)

The offset estimate is taken from the round trip with the smallest network time in the window,
whose legs are least disturbed by queueing (NTP's minimum filter).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class RoundTrip:
    """The four stamps of one answered target and what follows from them.

    Attributes:
        sequence: The target's sequence number.
        client_send_ns: t0, client monotonic clock, ns.
        server_receive_ns: t1, server monotonic clock, ns.
        server_send_ns: t2, server monotonic clock, ns.
        client_receive_ns: t3, client monotonic clock, ns.
    """

    sequence: int
    client_send_ns: int
    server_receive_ns: int
    server_send_ns: int
    client_receive_ns: int

    @property
    def round_trip_us(self) -> float:
        """t3 - t0, us."""
        return (self.client_receive_ns - self.client_send_ns) / 1e3

    @property
    def server_time_us(self) -> float:
        """t2 - t1, us: time from the server's receipt to its send stamp."""
        return (self.server_send_ns - self.server_receive_ns) / 1e3

    @property
    def network_us(self) -> float:
        """Round trip less the server's time, us: both network legs together."""
        return self.round_trip_us - self.server_time_us

    @property
    def clock_offset_ns(self) -> float:
        """Server clock minus client clock estimated from this exchange, ns."""
        return (
            (self.server_receive_ns - self.client_send_ns) + (self.server_send_ns - self.client_receive_ns)
        ) / 2


def tail_percentiles_us(values_us) -> dict[str, float]:
    """p50, p99, p999 and max of samples in us (all NaN when there are none)."""
    arr = np.asarray(values_us, dtype=float)
    if arr.size == 0:
        return {"p50": float("nan"), "p99": float("nan"), "p999": float("nan"), "max": float("nan")}
    p50, p99, p999 = np.percentile(arr, [50, 99, 99.9])
    return {"p50": float(p50), "p99": float(p99), "p999": float(p999), "max": float(arr.max())}


class RoundTripWindow:
    """The last `size` round trips with their percentiles and the clock-offset estimate."""

    def __init__(self, size: int = 10_000) -> None:
        self._trips: deque[RoundTrip] = deque(maxlen=size)

    def add(self, trip: RoundTrip) -> None:
        """Adds one answered target."""
        self._trips.append(trip)

    def __len__(self) -> int:
        return len(self._trips)

    def round_trips_us(self) -> np.ndarray:
        """All round trips in the window, us."""
        return np.array([t.round_trip_us for t in self._trips])

    def percentiles_us(self) -> dict[str, float]:
        """p50, p99, p999 and max of the round trip, us (NaN when empty)."""
        return tail_percentiles_us(self.round_trips_us())

    def clock_offset_ns(self) -> float:
        """Server minus client clock, ns, from the least-queued round trip (NaN when empty)."""
        if not self._trips:
            return float("nan")
        return min(self._trips, key=lambda t: t.network_us).clock_offset_ns

    def one_way_us(self, trip: RoundTrip) -> tuple[float, float]:
        """(uplink, downlink) estimates of one round trip, us, corrected by the window's offset."""
        off = self.clock_offset_ns()
        up = (trip.server_receive_ns - trip.client_send_ns - off) / 1e3
        down = (trip.client_receive_ns - trip.server_send_ns + off) / 1e3
        return up, down
