"""The server loop: one thread, ticks on absolute deadlines, targets answered as soon as polled.

Two kinds of work share the thread:

* targets: every robot's transport queue is polled, and what arrived is answered at
  once (a target never waits for a tick);
* ticks, at ``rate_hz`` on absolute deadlines: queries, stale detection, window
  rotation, the 10 Hz status report, the log line and, when no robot is active,
  garbage collection.

While targets flow (until ``busy_hold_s`` after the last one) the loop busy-polls:
measured on the 2-vCPU machine, a busy-polling server brought the 1 kHz closed-loop
round trip from p50 250-400 us (blocking receive: every wake-up crosses vCPUs) down to
80-120 us. When idle it sleeps to ``spin_us`` before the next tick and spins the rest,
polling the queues while spinning; a target then starts the busy phase again.

All of it runs in the thread that calls ``run`` (the main thread in the server
process, so that SIGINT/SIGTERM handlers run between two polls). Exceptions from a
robot's work are caught here, at the cycle boundary: the robot drops its pending
target with an INTERNAL_ERROR reply and the loop carries on.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Protocol

from pdqik.common.clock import MONOTONIC, Clock, PeriodicSchedule
from pdqik.common.statistics import Percentiles
from pdqik.server.runtime.gc_monitor import GcMonitor
from pdqik.server.runtime.options import ServerOptions
from pdqik.server.runtime.phase import PhaseKeeper
from pdqik.server.runtime.telemetry import LatencyWindow

_log = logging.getLogger("pdqik.server")

#: A tick later than this is counted by what the loop did just before it (``late_ticks``).
LATE_TICK_NS = 5_000
#: Thresholds of the whole-run late-tick counts in the stats, us.
LATE_TICK_THRESHOLDS_US = (2.0, 5.0, 20.0, 100.0, 1000.0)
# What the loop iteration before a tick did: answered a target, polled and found nothing
# (a late tick after it means the thread was held off the CPU or the GIL), waited
# (slept/spun) for the tick, or ran the previous tick.
_ANSWER, _POLL, _WAIT, _TICK = range(4)
LATE_TICK_CAUSES = ("after_answer", "after_empty_poll", "after_wait", "after_tick")


class Served(Protocol):
    """What the loop needs of one robot's service (service.RobotService is the real one)."""

    @property
    def robot_id(self) -> str:
        """The robot served."""
        ...

    def poll(self) -> bool:
        """Takes in and answers what arrived; True when a target arrived."""
        ...

    def on_tick(self, now_ns: int, tick_lateness: LatencyWindow, ticks_skipped: int) -> None:
        """The robot's tick work: queries, windows, state changes, the periodic status."""
        ...

    def is_fresh(self, now_ns: int) -> bool:
        """True while the robot's targets are fresh (it is being steered)."""
        ...

    @property
    def conflict(self) -> str | None:
        """Why the server must stop (another server serves the robot), or None."""
        ...

    def recover(self, exc: BaseException) -> None:
        """Cycle-boundary recovery after ``exc`` escaped poll or on_tick."""
        ...

    def log_line(self, now_ns: int, tick: Percentiles) -> str:
        """The compact log line."""
        ...

    def stats(self) -> dict:
        """Whole-run figures of this robot."""
        ...


class TickTask(Protocol):
    """Other work at ticks (the unknown-robot watcher)."""

    def serve(self) -> object:
        """Does the task's work for one tick."""
        ...

    def stats(self) -> dict:
        """Whole-run figures of the task."""
        ...


class ServerLoop:
    """Runs the services of one process until request_stop().

    Args:
        services: The robots served, each on the same session.
        options: Loop settings.
        gc_monitor: The process's garbage-collector monitor.
        unknown_robots: Answers targets for robots served nowhere, at ticks (None = not).
        clock: Time source (tests inject a simulated one).

    Attributes:
        tick_lateness: Lateness of every tick, ns samples (window and whole run).
        schedule: The tick schedule of the current or last run.
    """

    def __init__(
        self,
        services: Sequence[Served],
        options: ServerOptions,
        gc_monitor: GcMonitor,
        unknown_robots: TickTask | None = None,
        clock: Clock = MONOTONIC,
    ) -> None:
        self.services = tuple(services)
        self.options = options
        self._now = clock.now_ns
        self._sleep = clock.sleep
        self.tick_lateness = LatencyWindow(options.window_s)
        self.tick_lateness_serving = LatencyWindow(options.window_s)
        self.schedule: PeriodicSchedule | None = None
        self._gc = gc_monitor
        self.unknown_robots = unknown_robots
        self._unknown_errors = 0
        self._stop = False
        self.stop_reason: str | None = None  # set when a service must stop serving
        self._busy_until_ns = 0
        self._next_log_ns = 0
        self.started_ns = 0
        self.stopped_ns = 0
        self._gc_at_start = (0, 0)
        self.phase: PhaseKeeper | None = None
        self.late_ticks = [0] * len(LATE_TICK_CAUSES)

    def request_stop(self) -> None:
        """Asks run() to return after the current poll or tick (safe from a signal handler)."""
        self._stop = True

    @property
    def tick(self) -> int:
        """Ticks taken so far in the current or last run (0 before the first): the sequence
        the live viewer stamps its frames with."""
        sched = self.schedule
        return sched.ticks if sched is not None else 0

    @property
    def stop_requested(self) -> bool:
        """True once request_stop() was called."""
        return self._stop

    def run(self, *, max_ticks: int | None = None) -> None:
        """Loops until request_stop() (or ``max_ticks`` ticks, for tests)."""
        opts = self.options
        _mono = self._now
        self.started_ns = _mono()
        self._gc_at_start = (self._gc.collections, self._gc.total_ns)
        sched = self.schedule = PeriodicSchedule(opts.rate_hz, self.started_ns + opts.period_ns)
        phase = self.phase = PhaseKeeper(sched.period_ns)
        log_ns = round(opts.log_every_s * 1e9)
        self._next_log_ns = self.started_ns + log_ns if log_ns else 0
        self._busy_until_ns = 0
        record = self.tick_lateness.record_ns
        poll_sleep_s = opts.poll_sleep_s
        late_ticks, last = self.late_ticks, _WAIT
        while not self._stop:
            now = _mono()
            if now >= sched.next_deadline_ns:
                lateness = sched.advance(now)
                record(lateness)
                if lateness > LATE_TICK_NS:
                    late_ticks[last] += 1
                phase.tick(sched, now, lateness)
                if self._tick(now):
                    self.tick_lateness_serving.record_ns(lateness)
                last = _TICK
                if max_ticks is not None and sched.ticks >= max_ticks:
                    break
            elif self._poll():
                phase.arrival(now, sched.next_deadline_ns)
                self._busy_until_ns = _mono() + opts.busy_hold_ns
                last = _ANSWER
            elif now >= self._busy_until_ns:
                last = _ANSWER if self._idle_until(sched.next_deadline_ns) else _WAIT
            else:
                last = _POLL
                if poll_sleep_s:
                    self._sleep(poll_sleep_s)
        self.stopped_ns = _mono()

    def _poll(self) -> bool:
        got = False
        for service in self.services:
            try:
                got = service.poll() or got
            except Exception as exc:  # cycle boundary: keep serving the other targets
                service.recover(exc)
        return got

    def _idle_until(self, deadline_ns: int) -> bool:
        """Sleeps to spin_ns before the deadline, then spins to it polling the queues;
        True when a target was answered on the way (the wait then ends early)."""
        _mono = self._now
        remaining = deadline_ns - _mono() - self.options.spin_ns
        if remaining > 0:
            self._sleep(remaining / 1e9)
        while not self._stop and (now := _mono()) < deadline_ns:
            if self._poll():
                if self.phase is not None:
                    self.phase.arrival(now, deadline_ns)
                self._busy_until_ns = _mono() + self.options.busy_hold_ns
                return True
        return False

    def _tick(self, now_ns: int) -> bool:
        """The tick's work; True when some robot had a fresh target (the loop is serving)."""
        skipped = self.schedule.skipped if self.schedule else 0
        fresh = False
        for service in self.services:
            try:
                service.on_tick(now_ns, self.tick_lateness, skipped)
                fresh = fresh or service.is_fresh(now_ns)
            except Exception as exc:
                service.recover(exc)
            if service.conflict is not None and self.stop_reason is None:
                self.stop_reason = service.conflict
                self._stop = True
        if self.unknown_robots is not None:
            try:
                self.unknown_robots.serve()
            except Exception:  # cycle boundary: the robots' work must go on
                self._unknown_errors += 1
                if self._unknown_errors <= 10:
                    _log.exception("pdq-server: answering a target for an unknown robot failed")
        if now_ns >= self.tick_lateness.next_rotate_ns:  # once per sub-window (its tick: a compare)
            self.tick_lateness.rotate(now_ns)
            self.tick_lateness_serving.rotate(now_ns)
        if not fresh:
            self._gc.collect_if_idle(now_ns)
        if self._next_log_ns and now_ns >= self._next_log_ns:
            self._next_log_ns += round(self.options.log_every_s * 1e9)
            tick = self.tick_lateness.window()
            for service in self.services:
                _log.info("%s", service.log_line(now_ns, tick))
        return fresh

    def stats(self) -> dict:
        """Whole-run figures of this loop and its robots (for --stats-json and benchmarks)."""
        sched = self.schedule
        end = self.stopped_ns or self._now()
        robots = {s.robot_id: s.stats() for s in self.services}
        return {
            "run_s": (end - self.started_ns) / 1e9 if self.started_ns else 0.0,
            "rate_hz": self.options.rate_hz,
            "ticks": sched.ticks if sched else 0,
            "ticks_skipped": sched.skipped if sched else 0,
            "phase_shifts": sched.phase_shifts if sched else 0,
            "tick_lateness_us": self.tick_lateness.total().as_dict(),
            "ticks_later_than_us": self.tick_lateness.total_over(LATE_TICK_THRESHOLDS_US),
            "tick_lateness_serving_us": self.tick_lateness_serving.total().as_dict(),
            "serving_ticks_later_than_us": self.tick_lateness_serving.total_over(LATE_TICK_THRESHOLDS_US),
            "late_ticks": {
                "threshold_us": LATE_TICK_NS / 1000.0,
                **dict(zip(LATE_TICK_CAUSES, self.late_ticks, strict=False)),
            },
            "histograms": {
                "tick_lateness": self.tick_lateness.total_histogram(),
                "tick_lateness_serving": self.tick_lateness_serving.total_histogram(),
            },
            "gc": {
                "collections": self._gc.collections,
                "total_ms": self._gc.total_ns / 1e6,
                "collections_in_loop": self._gc.collections - self._gc_at_start[0],
                "in_loop_ms": (self._gc.total_ns - self._gc_at_start[1]) / 1e6,
                "frozen_objects": self._gc.frozen_objects,
            },
            "robots": robots,
            "unknown_robots": (
                {**self.unknown_robots.stats(), "errors": self._unknown_errors}
                if self.unknown_robots is not None
                else None
            ),
        }
