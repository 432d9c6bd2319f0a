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
import time
from collections.abc import Sequence

from .clock import PeriodicSchedule
from .gc_monitor import GcMonitor
from .phase import PhaseKeeper
from .server_options import ServerOptions
from .service import RobotService
from .telemetry import LatencyWindow
from .unknown_robots import UnknownRobotWatcher

_log = logging.getLogger("pdqik.server")
_mono = time.monotonic_ns

#: A tick later than this is counted by what the loop did just before it (``late_ticks``).
LATE_TICK_NS = 5_000
#: Thresholds of the whole-run late-tick counts in the stats, us.
LATE_TICK_THRESHOLDS_US = (2.0, 5.0, 20.0, 100.0, 1000.0)
# What the loop iteration before a tick did: answered a target, polled and found nothing
# (a late tick after it means the thread was held off the CPU or the GIL), waited
# (slept/spun) for the tick, or ran the previous tick.
_ANSWER, _POLL, _WAIT, _TICK = range(4)
LATE_TICK_CAUSES = ("after_answer", "after_empty_poll", "after_wait", "after_tick")

class ServerLoop:
    """Runs the services of one process until request_stop().

    Args:
        services: The robots served, each on the same session.
        options: Loop settings.
        gc_monitor: The process's garbage-collector monitor.
        unknown_robots: Answers targets for robots served nowhere, at ticks (None = not).

    Attributes:
        tick_lateness: Lateness of every tick, ns samples (window and whole run).
        schedule: The tick schedule of the current or last run.
    """

    def __init__(self, services: Sequence[RobotService], options: ServerOptions,
                 gc_monitor: GcMonitor, unknown_robots: UnknownRobotWatcher | None = None) -> None:
        self.services = tuple(services)
        self.options = options
        self.tick_lateness = LatencyWindow(options.window_s)
        self.tick_lateness_serving = LatencyWindow(options.window_s)
        self.schedule: PeriodicSchedule | None = None
        self._gc = gc_monitor
        self.unknown_robots = unknown_robots
        self._unknown_errors = 0
        self._stop = False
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
                    time.sleep(poll_sleep_s)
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
        remaining = deadline_ns - _mono() - self.options.spin_ns
        if remaining > 0:
            time.sleep(remaining / 1e9)
        while not self._stop and (now := _mono()) < deadline_ns:
            if self._poll():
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
        if self.unknown_robots is not None:
            try:
                self.unknown_robots.serve()
            except Exception:  # cycle boundary: the robots' work must go on
                self._unknown_errors += 1
                if self._unknown_errors <= 10:
                    _log.exception("pdq-server: answering a target for an unknown robot failed")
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
        end = self.stopped_ns or _mono()
        robots = {}
        for s in self.services:
            r = s.responder
            robots[s.robot.robot_id] = {
                "counters": _counters_dict(r.counters),
                "receive_to_publish_us": percentile_dict(r.receive_to_publish.total()),
                "solve_time_us": percentile_dict(r.solve_time.total()),
                "histograms": {"receive_to_publish": r.receive_to_publish.total_histogram(),
                               "solve_time": r.solve_time.total_histogram()},
                "internal_errors": s.internal_errors,
                "deadline_us": self.options.deadline_ns / 1000.0,
            }
        return {
            "run_s": (end - self.started_ns) / 1e9 if self.started_ns else 0.0,
            "rate_hz": self.options.rate_hz,
            "ticks": sched.ticks if sched else 0,
            "ticks_skipped": sched.skipped if sched else 0,
            "phase_shifts": sched.phase_shifts if sched else 0,
            "tick_lateness_us": percentile_dict(self.tick_lateness.total()),
            "ticks_later_than_us": self.tick_lateness.total_over(LATE_TICK_THRESHOLDS_US),
            "tick_lateness_serving_us": percentile_dict(self.tick_lateness_serving.total()),
            "serving_ticks_later_than_us":
                self.tick_lateness_serving.total_over(LATE_TICK_THRESHOLDS_US),
            "late_ticks": {"threshold_us": LATE_TICK_NS / 1000.0,
                           **dict(zip(LATE_TICK_CAUSES, self.late_ticks))},
            "histograms": {"tick_lateness": self.tick_lateness.total_histogram(),
                           "tick_lateness_serving": self.tick_lateness_serving.total_histogram()},
            "gc": {"collections": self._gc.collections, "total_ms": self._gc.total_ns / 1e6,
                   "collections_in_loop": self._gc.collections - self._gc_at_start[0],
                   "in_loop_ms": (self._gc.total_ns - self._gc_at_start[1]) / 1e6,
                   "frozen_objects": self._gc.frozen_objects},
            "robots": robots,
            "unknown_robots": ({**self.unknown_robots.stats(), "errors": self._unknown_errors}
                               if self.unknown_robots is not None else None),
        }


def percentile_dict(p) -> dict:
    """A PercentileValues as the {p50, p99, p999, max, count} dict of the JSON reports (us)."""
    return {"p50": p.p50_us, "p99": p.p99_us, "p999": p.p999_us, "max": p.max_us,
            "count": p.count}


def _counters_dict(c) -> dict:
    return {name: getattr(c, name) for name in c.__slots__ if name != "last_target_ns"}
