"""The server's loop settings, validated once at start-up."""

from __future__ import annotations

import math
from dataclasses import dataclass

from pdqik.proto.keys import DEFAULT_PREFIX, validate_prefix
from pdqik.proto.limits import DEFAULT_MAX_TARGET_AGE_MS, MAX_TARGET_AGE_MS
from pdqik.server.runtime.clients import DEFAULT_CLIENT_IDLE_S, DEFAULT_MAX_CLIENTS
from pdqik.server.runtime.errors import ServerOptionsError
from pdqik.server.runtime.queries import (
    DEFAULT_BUSY_PER_TICK,
    DEFAULT_QUERIES_PER_TICK,
    DEFAULT_QUERY_BUDGET_US,
    QUEUE_DEPTH,
)

_NS_PER_US = 1000


def _check(
    name: str,
    value: object,
    low: float,
    high: float,
    hint: str,
    *,
    low_open: bool = False,
    integer: bool = False,
) -> None:
    kinds = (int,) if integer else (int, float)
    ok = False
    if not isinstance(value, bool) and isinstance(value, kinds) and math.isfinite(value):
        ok = (value > low if low_open else value >= low) and value <= high
    if not ok:
        left = "(" if low_open else "["
        kind = "an integer" if integer else "a number"
        raise ServerOptionsError(f"{name} = {value!r}; allowed {kind} in {left}{low:g}, {high:g}]; {hint}")


@dataclass(frozen=True, slots=True)
class ServerOptions:
    """How the loop runs; one set for every robot the process serves.

    Attributes:
        rate_hz: Tick rate of the loop's own work (stale detection, telemetry), Hz.
        deadline_us: The server's time budget from a target's receipt to its solution's send
            stamp, us; None = one tick period.
        max_age_ms: A streamed target older than this when taken up (from its client's send,
            beyond the client's delay floor) is answered EXPIRED, unless it sets its own
            Target.max_age_ms, ms.
        stale_ms: A robot with no valid target for longer than this is STALE (its
            last configuration is held), ms.
        status_hz: ServerStatus messages per second per robot, Hz.
        log_every_s: Seconds between compact log lines; 0 = no log lines.
        window_s: Length of the sliding percentile window, s.
        spin_us: Busy-wait at the end of each sleep when pacing ticks, us.
        busy_hold_s: After a target, poll the transport without sleeping for this
            long (lowest latency, one core busy); 0 = always sleep-then-spin to the
            next tick, so targets are then taken in at ticks and in spin windows, s.
        poll_sleep_us: While busy-polling, sleep this long after an empty poll; 0 =
            spin (lowest latency under SCHED_OTHER). A short sleep lets a SCHED_FIFO
            loop thread poll without being throttled for spinning, us.
        drain_budget_us: Longest time spent taking queued targets in before the
            newest one is solved (bounds a burst's effect on the tick), us.
        channel_capacity: Targets the transport may queue per robot (a burst up to
            this size is counted, not dropped).
        warmup_solves: Solves run per robot before its liveliness token appears.
        prefix: Key prefix of every robot's keys.
        max_clients: Clients served at once per robot; a target from one more is answered BUSY.
        client_idle_s: A client that sent nothing this long is forgotten (its slot freed), s.
        queries_per_tick: Info and solve queries answered per tick and robot.
        query_budget_us: Time per tick and robot for answering queries (the first always
            runs), us.
        busy_queries_per_tick: Queries answered BUSY per tick and robot beyond those.
        query_queue: Queries waiting for their tick at most per robot; one more is BUSY.
    """

    rate_hz: float = 1000.0
    deadline_us: float | None = None
    max_age_ms: float = DEFAULT_MAX_TARGET_AGE_MS
    stale_ms: float = 100.0
    status_hz: float = 10.0
    log_every_s: float = 5.0
    window_s: float = 10.0
    spin_us: float = 300.0
    busy_hold_s: float = 2.0
    poll_sleep_us: float = 0.0
    drain_budget_us: float = 200.0
    channel_capacity: int = 16384
    warmup_solves: int = 200
    prefix: str = DEFAULT_PREFIX
    max_clients: int = DEFAULT_MAX_CLIENTS
    client_idle_s: float = DEFAULT_CLIENT_IDLE_S
    queries_per_tick: int = DEFAULT_QUERIES_PER_TICK
    query_budget_us: float = DEFAULT_QUERY_BUDGET_US
    busy_queries_per_tick: int = DEFAULT_BUSY_PER_TICK
    query_queue: int = QUEUE_DEPTH

    def __post_init__(self) -> None:
        _check("rate_hz", self.rate_hz, 0.0, 20_000.0, "pass e.g. --rate 1000", low_open=True)
        if self.deadline_us is not None:
            _check(
                "deadline_us",
                self.deadline_us,
                0.0,
                10e6,
                "pass the budget in us, e.g. --deadline-us 1000",
                low_open=True,
            )
        _check(
            "max_age_ms", self.max_age_ms, 0.0, MAX_TARGET_AGE_MS, "pass e.g. --max-age-ms 100", low_open=True
        )
        _check("stale_ms", self.stale_ms, 0.0, 3.6e6, "pass e.g. --stale-ms 100", low_open=True)
        _check(
            "status_hz",
            self.status_hz,
            0.0,
            min(1000.0, self.rate_hz),
            "the status rate must be > 0 and at most the tick rate",
            low_open=True,
        )
        _check("log_every_s", self.log_every_s, 0.0, 86400.0, "0 turns log lines off")
        _check("window_s", self.window_s, 0.0, 3600.0, "pass e.g. --window-s 10", low_open=True)
        _check("spin_us", self.spin_us, 0.0, 1e6, "pass e.g. --spin-us 300")
        _check("busy_hold_s", self.busy_hold_s, 0.0, 1e9, "0 never busy-polls")
        _check("poll_sleep_us", self.poll_sleep_us, 0.0, 1e5, "0 spins; e.g. 20")
        _check("drain_budget_us", self.drain_budget_us, 1.0, 1e6, "pass e.g. 200")
        _check("channel_capacity", self.channel_capacity, 1, 1 << 24, "pass e.g. 16384", integer=True)
        _check("warmup_solves", self.warmup_solves, 0, 1_000_000, "pass e.g. 200", integer=True)
        _check("max_clients", self.max_clients, 1, 1024, "pass e.g. --max-clients 8", integer=True)
        _check("client_idle_s", self.client_idle_s, 0.0, 86400.0, "pass e.g. 10", low_open=True)
        _check("queries_per_tick", self.queries_per_tick, 1, 1000, "pass e.g. 4", integer=True)
        _check("query_budget_us", self.query_budget_us, 0.0, 1e6, "pass e.g. 200")
        _check("query_queue", self.query_queue, 1, 100_000, "pass e.g. 64", integer=True)
        _check("busy_queries_per_tick", self.busy_queries_per_tick, 0, 10_000, "pass e.g. 32", integer=True)
        try:
            validate_prefix(self.prefix)
        except ValueError as exc:
            raise ServerOptionsError(str(exc)) from None

    @property
    def period_ns(self) -> int:
        """Tick period, ns."""
        return max(1, round(1e9 / self.rate_hz))

    @property
    def deadline_ns(self) -> int:
        """The per-target budget, ns (one period when deadline_us is None)."""
        if self.deadline_us is None:
            return self.period_ns
        return max(1, round(self.deadline_us * _NS_PER_US))

    @property
    def stale_ns(self) -> int:
        """Stale time, ns."""
        return round(self.stale_ms * 1e6)

    @property
    def status_period_ns(self) -> int:
        """Time between status messages, ns."""
        return round(1e9 / self.status_hz)

    @property
    def spin_ns(self) -> int:
        """Spin window, ns."""
        return round(self.spin_us * _NS_PER_US)

    @property
    def busy_hold_ns(self) -> int:
        """Busy-poll hold time after a target, ns."""
        return round(self.busy_hold_s * 1e9)

    @property
    def poll_sleep_s(self) -> float:
        """Sleep after an empty busy poll, s."""
        return self.poll_sleep_us / 1e6

    @property
    def drain_budget_ns(self) -> int:
        """Drain budget, ns."""
        return round(self.drain_budget_us * _NS_PER_US)
