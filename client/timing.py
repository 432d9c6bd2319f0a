"""Clock handling on the client: round trips and one-way estimates from echoed times.

Every Solution echoes the target's sequence number and client send time and adds the server's
receive and send times (server monotonic clock, another epoch unless on the same host). With
t0 = client send, t1 = server receive, t2 = server send, t3 = client receive:

    round trip      = t3 - t0
    server time     = t2 - t1                     (same clock: exact)
    network time    = round trip - server time    (both legs together)
    clock offset    = ((t1 - t0) + (t2 - t3)) / 2 (server minus client, NTP's estimate)
    uplink  ~ t1 - t0 - offset, downlink ~ t3 - t2 + offset   (split evenly around the offset)

The offset estimate is taken from the round trip with the smallest network time seen, whose
legs are least disturbed by queueing (NTP's minimum filter). Percentiles cover the whole run
(a histogram), never only the last N round trips.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from pdqik.common.statistics import LatencyHistogram, Percentiles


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


def _as_dict(p: Percentiles) -> dict[str, float]:
    return {"p50": p.p50_us, "p99": p.p99_us, "p999": p.p999_us, "max": p.max_us}


class RoundTripStats:
    """Every round trip of a run (a log-linear histogram: whole run, constant memory) and the
    clock-offset estimate of the least-queued one. Thread-safe: Zenoh's threads add, any reads."""

    def __init__(self) -> None:
        self._histogram = LatencyHistogram()
        self._best: RoundTrip | None = None
        self._lock = threading.Lock()

    def add(self, trip: RoundTrip) -> None:
        """Adds one answered target."""
        with self._lock:
            self._histogram.record_ns(max(0, trip.client_receive_ns - trip.client_send_ns))
            if self._best is None or trip.network_us < self._best.network_us:
                self._best = trip

    def __len__(self) -> int:
        with self._lock:
            return self._histogram.count

    def percentiles_us(self) -> dict[str, float]:
        """p50, p99, p999 and max of every round trip so far, us (NaN when none)."""
        with self._lock:
            return _as_dict(self._histogram.percentiles())

    def histogram(self) -> dict:
        """Every round trip so far as a sparse histogram (statistics.histogram_percentiles pools them)."""
        with self._lock:
            return self._histogram.sparse()

    def clock_offset_ns(self) -> float:
        """Server minus client clock, ns, from the least-queued round trip (NaN when none)."""
        with self._lock:
            return float("nan") if self._best is None else self._best.clock_offset_ns

    def one_way_us(self, trip: RoundTrip) -> tuple[float, float]:
        """(uplink, downlink) estimates of one round trip, us, corrected by the offset estimate."""
        off = self.clock_offset_ns()
        up = (trip.server_receive_ns - trip.client_send_ns - off) / 1e3
        down = (trip.client_receive_ns - trip.server_send_ns + off) / 1e3
        return up, down
