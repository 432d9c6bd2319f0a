"""The measured process of `pdq-bench callgrind`: the real server parts, run under callgrind.

It builds what pdq-server builds (a Zenoh session listening on loopback, one RobotService per
robot, the unknown-robot watcher, the ServerLoop, the warm-up, the frozen heap), then serves
rounds of targets from the benchmark's closed-loop client: in each round every robot gets one
target, and the loop's own poll takes them in and answers them (receive, decode, Tracker, encode,
put). Between two rounds the loop waits in a blocking receive instead of busy-polling, so that
waiting costs no instructions (a busy poll's count depends only on how long it waits): the one
difference from pdq-server, whose poll finds the same sample with try_recv.

The phases, each between callgrind marks (``zero`` ... ``dump(name)``):

* ``rounds_with_ticks``: rounds with one loop tick each (what a 1 kHz server does per answer of
  a 1 kHz client), the tick's time advanced by one period per round;
* ``rounds``: rounds alone, the answers' own cost, with the one part of a tick that grows with
  the targets rather than with time: the unknown-robot watcher's look at each of them (its
  wildcard subscription receives every target; left unread, the samples it holds would also
  keep Zenoh's receive buffers from being reused);
* ``ticks``: ticks with no target (the loop's cost per tick of idle robots).

Run by `pdq-bench callgrind` as ``valgrind --tool=callgrind ... python -m
pdqik.bench.callgrind_server ...``; it prints one JSON line of counters when done.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

from pdqik.bench.callgrind_marks import CallgrindMarks
from pdqik.common.target_paths import circle
from pdqik.proto.pose import Pose
from pdqik.proto.transport import TransportOptions, open_from_options
from pdqik.server.core.robot import RobotModel, load_robot
from pdqik.server.core.solver import IkSolver
from pdqik.server.runtime.gc_monitor import GcMonitor
from pdqik.server.runtime.loop import ServerLoop
from pdqik.server.runtime.options import ServerOptions
from pdqik.server.runtime.service import RobotService
from pdqik.server.runtime.unknown_robots import UnknownRobotWatcher

#: The step of the benchmark's circle, mm (the paper's).
CIRCLE_STEP_MM = 0.01
#: What the child prints once its robots are alive and instrumentation is on.
READY_LINE = "pdq-callgrind ready"
#: The measured server's budget: valgrind runs it some 50 times slower, and a miss would add its
#: message to every answer (a cost the real server does not pay on time), us.
DEADLINE_US = 10e6
#: The longest target age allowed, for the same reason, ms.
MAX_AGE_MS = 10_000.0
#: The drain's budget: long enough that valgrind's slowness never cuts a drain short before its
#: last (empty) receive, as the real server's never is at one target per poll, us.
DRAIN_BUDGET_US = 1e6


def robots_of(path: Path, count: int) -> list[RobotModel]:
    """``count`` robots of the file's geometry: the file's own id for one, ``<id>-<i>`` for more."""
    robot = load_robot(path)
    if count == 1:
        return [robot]
    return [replace(robot, robot_id=f"{robot.robot_id}-{i}") for i in range(count)]


class _BlockingFirst:
    """A robot's target channel whose first receive of each poll blocks (see the module docstring)."""

    __slots__ = ("_first", "_recv", "_try_recv")

    def __init__(self, subscriber) -> None:
        self._recv, self._try_recv = subscriber.recv, subscriber.try_recv
        self._first = True

    def arm(self) -> None:
        """The next receive blocks (called before each round)."""
        self._first = True

    def __call__(self):
        if self._first:
            self._first = False
            return self._recv()
        return self._try_recv()


def _start_on_the_circle(service: RobotService) -> None:
    """Puts the robot where the benchmark's circle starts, as a finished approach would (at a
    1 kHz pace an approach from the first guess takes a second of motion, a thousand rounds
    under valgrind; the rounds before the marks then only settle the stream)."""
    robot = service.robot
    start = circle(robot.total_length_mm, CIRCLE_STEP_MM).poses()[0]
    result = IkSolver(robot, build=service.solver.build_info).solve(Pose(tuple(start[:3]), tuple(start[3:])))
    service.tracker.reset(result.configuration())


def _block_between_rounds(services: list[RobotService]) -> list[_BlockingFirst]:
    channels = []
    for service in services:
        channel = service._try_target = _BlockingFirst(service._targets)
        channels.append(channel)
    return channels


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m pdqik.bench.callgrind_server", description=__doc__)
    p.add_argument("--robot", type=Path, required=True, help="robot file")
    p.add_argument("--robots", type=int, default=1, help="robots of that geometry served at once")
    p.add_argument("--listen", required=True, help="loopback endpoint, e.g. tcp/127.0.0.1:7447")
    p.add_argument("--warmup-rounds", type=int, required=True, help="rounds before the first mark")
    p.add_argument("--rounds", type=int, required=True, help="rounds of each measured phase")
    p.add_argument("--ticks", type=int, required=True, help="idle ticks measured")
    return p


def main(argv: list[str] | None = None) -> int:
    """Serves the benchmark's rounds under the marks; returns 0."""
    args = _parser().parse_args(argv)
    marks = CallgrindMarks()
    options = ServerOptions(
        deadline_us=DEADLINE_US, max_age_ms=MAX_AGE_MS, drain_budget_us=DRAIN_BUDGET_US, log_every_s=0.0
    )
    robots = robots_of(args.robot, args.robots)
    gc_monitor = GcMonitor().install()
    with open_from_options(TransportOptions(role="server", listen=(args.listen,))) as session:
        services = [RobotService(session, r, options, gc_monitor, index=i) for i, r in enumerate(robots)]
        unknown = UnknownRobotWatcher(session, options.prefix, tuple(r.robot_id for r in robots))
        loop = ServerLoop(services, options, gc_monitor, unknown_robots=unknown)
        for service in services:
            service.warm_up()
            _start_on_the_circle(service)
        gc_monitor.freeze()
        channels = _block_between_rounds(services)

        def answer_round() -> None:
            for channel in channels:
                channel.arm()
            loop._poll()

        for service in services:
            service.declare_alive()
        marks.start_instrumentation()
        print(READY_LINE, flush=True)
        _phases(args, loop, answer_round, marks, _Ticks(options.period_ns))
        counters = {s.robot_id: s.responder.counters().answered for s in services}
        for service in services:
            service.withdraw()
    gc_monitor.uninstall()
    print(json.dumps({"answered": counters, "under_valgrind": marks.under_valgrind}), flush=True)
    return 0


def _phases(
    args: argparse.Namespace, loop: ServerLoop, answer_round, marks: CallgrindMarks, now: _Ticks
) -> None:
    """The warm-up rounds, then the three measured phases, each between marks."""
    for _ in range(args.warmup_rounds):
        answer_round()
        loop._tick(now.next())
    marks.zero()
    for _ in range(args.rounds):
        answer_round()
        loop._tick(now.next())
    marks.dump("rounds_with_ticks")
    watcher = loop.unknown_robots
    for _ in range(args.rounds):
        answer_round()
        if watcher is not None:
            watcher.serve()
    marks.dump("rounds")
    for _ in range(args.ticks):
        loop._tick(now.next())
    marks.dump("ticks")


class _Ticks:
    """The ticks' clock: one period per tick from the start (valgrind's slowness stays out of it)."""

    def __init__(self, period_ns: int) -> None:
        self._now, self._period = time.monotonic_ns(), period_ns

    def next(self) -> int:
        self._now += self._period
        return self._now


if __name__ == "__main__":
    sys.exit(main())
