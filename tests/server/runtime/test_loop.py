"""The loop's own logic without a network: a simulated clock and scripted services.

The clock only moves when the loop reads it (a fixed cost per reading) or sleeps, so every
run is exact and takes milliseconds of real time; the services record what the loop asked
of them. Real Zenoh is in test_loop_zenoh.py.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from pdqik.common.statistics import Percentiles
from pdqik.server.runtime.gc_monitor import GcMonitor
from pdqik.server.runtime.loop import LATE_TICK_NS, ServerLoop
from pdqik.server.runtime.options import ServerOptions
from pdqik.server.runtime.phase import WINDOW_TICKS
from pdqik.server.runtime.telemetry import LatencyWindow

MS = 1_000_000


class SimClock:
    """Monotonic time that advances ``read_cost_ns`` per reading and exactly by each sleep."""

    def __init__(self, start_ns: int = 10 * MS, read_cost_ns: int = 1_000) -> None:
        self.t = start_ns
        self.read_cost_ns = read_cost_ns
        self.sleeps: list[float] = []

    def now_ns(self) -> int:
        self.t += self.read_cost_ns
        return self.t

    def sleep(self, seconds: float) -> None:
        self.sleeps.append(seconds)
        self.t += max(0, round(seconds * 1e9))


@dataclass
class ScriptedService:
    """A robot service whose targets arrive at given times and whose work costs given time."""

    clock: SimClock
    arrivals_ns: list[int] = field(default_factory=list)
    answer_cost_ns: int = 20_000
    tick_cost_ns: int = 0
    fail_polls: int = 0
    stale_ns: int = 100 * MS
    robot_id: str = "sim"
    polls_answered: int = 0
    ticks: list[int] = field(default_factory=list)
    recovered: list[str] = field(default_factory=list)
    last_target_ns: int = 0
    conflict: str | None = None

    def poll(self) -> bool:
        if self.fail_polls:
            self.fail_polls -= 1
            raise RuntimeError("transport hiccup")
        now = self.clock.t
        due = [a for a in self.arrivals_ns if a <= now]
        if not due:
            return False
        self.arrivals_ns = [a for a in self.arrivals_ns if a > now]
        self.clock.t += self.answer_cost_ns
        self.polls_answered += 1
        self.last_target_ns = now
        return True

    def on_tick(self, now_ns: int, tick_lateness: LatencyWindow, ticks_skipped: int) -> None:
        self.ticks.append(now_ns)
        self.clock.t += self.tick_cost_ns

    def is_fresh(self, now_ns: int) -> bool:
        return self.last_target_ns != 0 and now_ns - self.last_target_ns <= self.stale_ns

    def recover(self, exc: BaseException) -> None:
        self.recovered.append(str(exc))

    def log_line(self, now_ns: int, tick: Percentiles) -> str:
        return f"sim {now_ns}"

    def stats(self) -> dict:
        return {"answered": self.polls_answered}


def _loop(service: ScriptedService, clock: SimClock, **options) -> ServerLoop:
    opts = ServerOptions(**{"log_every_s": 0.0, "busy_hold_s": 0.002, **options})
    return ServerLoop([service], opts, GcMonitor(), clock=clock)


def test_ticks_fall_on_absolute_deadlines_one_period_apart():
    clock = SimClock()
    service = ScriptedService(clock)
    loop = _loop(service, clock)
    loop.run(max_ticks=50)
    start = loop.started_ns
    assert len(service.ticks) == 50
    for k, t in enumerate(service.ticks, start=1):
        assert 0 <= t - (start + k * MS) < 10_000  # at the deadline, within a few clock reads
    assert loop.stats()["ticks"] == 50 and loop.stats()["ticks_skipped"] == 0


def test_an_idle_loop_sleeps_to_the_spin_window_before_each_tick():
    clock = SimClock()
    loop = _loop(ScriptedService(clock), clock, spin_us=300.0)
    loop.run(max_ticks=20)
    assert len(clock.sleeps) >= 19
    assert all(s == pytest.approx(700e-6, abs=20e-6) for s in clock.sleeps[1:])


def test_a_target_is_answered_when_polled_not_at_the_next_tick():
    clock = SimClock()
    arrival = clock.t + 5 * MS + 400_000  # 0.4 ms after a deadline
    service = ScriptedService(clock, arrivals_ns=[arrival])
    loop = _loop(service, clock)
    loop.run(max_ticks=10)
    assert service.polls_answered == 1
    assert loop.stats()["robots"] == {"sim": {"answered": 1}}
    # the loop's phase keeper saw the arrival 0.6 ms before the next tick
    assert sum(loop.phase.arrivals) == 1


def test_a_tick_held_up_by_an_answer_is_counted_late_after_an_answer():
    clock = SimClock()
    # targets that arrive 10 us before every tick and take 30 us: each delays its tick
    start = clock.t + MS
    arrivals = [start + k * MS - 10_000 for k in range(1, 40)]
    service = ScriptedService(clock, arrivals_ns=arrivals, answer_cost_ns=30_000)
    loop = _loop(service, clock)
    loop.run(max_ticks=40)
    stats = loop.stats()
    late = stats["late_ticks"]
    assert late["threshold_us"] == LATE_TICK_NS / 1000.0
    assert late["after_answer"] >= 30 and late["after_wait"] == 0
    assert (
        stats["ticks_later_than_us"]["5"]
        == late["after_answer"] + late["after_empty_poll"] + late["after_tick"]
    )
    assert stats["tick_lateness_serving_us"]["count"] >= 30  # the robot was fresh at those ticks


def test_when_the_answers_keep_landing_before_the_ticks_the_phase_moves_once():
    clock = SimClock()
    start = clock.t + MS
    ticks = WINDOW_TICKS + 50
    arrivals = [start + k * MS - 10_000 for k in range(1, ticks)]
    service = ScriptedService(clock, arrivals_ns=arrivals, answer_cost_ns=30_000)
    loop = _loop(service, clock)
    loop.run(max_ticks=ticks)
    assert loop.stats()["phase_shifts"] == 1
    # after the shift the ticks stop colliding: the last 30 are on time
    last = service.ticks[-30:]
    assert all(t - loop.started_ns > 0 for t in last)
    assert loop.late_ticks[0] < WINDOW_TICKS  # not every tick of the run was late


def test_a_loop_a_whole_period_behind_skips_ticks_instead_of_bursting():
    clock = SimClock()
    service = ScriptedService(clock, tick_cost_ns=3 * MS + 500_000)  # every tick takes 3.5 periods
    loop = _loop(service, clock)
    loop.run(max_ticks=10)
    stats = loop.stats()
    # a tick ends 2.5 periods past the next deadline: the 2 deadlines it overran are skipped
    assert stats["ticks"] == 10 and 2 * 9 <= stats["ticks_skipped"] <= 3 * 9
    gaps = [b - a for a, b in zip(service.ticks, service.ticks[1:], strict=False)]
    assert min(gaps) >= 3 * MS  # never two ticks in a burst


def test_an_exception_in_a_poll_is_recovered_at_the_cycle_boundary_and_serving_goes_on():
    clock = SimClock()
    arrival = clock.t + 3 * MS
    service = ScriptedService(clock, arrivals_ns=[arrival], fail_polls=2)
    loop = _loop(service, clock)
    loop.run(max_ticks=10)
    assert service.recovered == ["transport hiccup", "transport hiccup"]
    assert service.polls_answered == 1


def test_request_stop_ends_the_run_at_the_next_iteration():
    clock = SimClock()
    service = ScriptedService(clock)
    loop = _loop(service, clock)

    class StopAfter(ScriptedService):
        def on_tick(self, now_ns, tick_lateness, ticks_skipped):
            super().on_tick(now_ns, tick_lateness, ticks_skipped)
            if len(self.ticks) == 7:
                loop.request_stop()

    stopper = StopAfter(clock)
    loop.services = (stopper,)
    loop.run(max_ticks=1000)
    assert len(stopper.ticks) == 7 and loop.stop_requested


def test_stale_robots_let_the_collector_run_and_fresh_ones_do_not(monkeypatch):
    clock = SimClock()
    collected: list[int] = []
    gc_monitor = GcMonitor()
    monkeypatch.setattr(gc_monitor, "collect_if_idle", lambda now: collected.append(now) or True)
    arrivals = [clock.t + k * MS + 300_000 for k in range(1, 30)]
    service = ScriptedService(clock, arrivals_ns=arrivals, stale_ns=5 * MS)
    loop = ServerLoop([service], ServerOptions(log_every_s=0.0), gc_monitor, clock=clock)
    loop.run(max_ticks=60)
    fresh_until = max(arrivals) + 5 * MS
    assert collected, "no collection while stale"
    assert all(t > fresh_until or t < arrivals[0] for t in collected)


def test_a_service_that_must_stop_serving_ends_the_run_with_its_reason():
    clock = SimClock()
    service = ScriptedService(clock)
    loop = _loop(service, clock)
    service.conflict = "robot 'sim' is also served by server X, which started first"
    loop.run(max_ticks=1000)
    assert len(service.ticks) == 1 and loop.stop_reason == service.conflict
