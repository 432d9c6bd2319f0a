"""Answering one robot's streamed targets: take them in, then answer each client's newest.

The transport hands over every payload it queued since the last poll; ``take`` (intake.py)
decodes each, admits its client, keeps sequences in order and leaves each client at most one
pending target (the older ones are superseded and listed in that client's Solution, so that a
client can tell superseded from lost). ``flush`` then answers every pending target, in arrival
order, in one compiled call each (answer_step.py: csrc/pdq_answer.c around the Tracker's compiled
answer, core/csrc/pdq_track.c), publishes the Solution and counts it. What the compiled step
does not finish comes back here, each case once:

* the target is older than its maximum age (its client's send plus that client's delay floor,
  clients.py): it is not solved but answered EXPIRED with the configuration the robot holds,
  counted as expired (the link's lateness, not the server's);
* the Tracker needs its search (a far jump, an unsolved target): ``Tracker.resume`` runs a
  bounded slice of it, and the step goes on from there;
* the status is not OK (LIMITED, SEARCHING, the solver's other outcomes): the message says how
  far the configuration sent is from the target, and why;
* the solver refused the pose (the decoders accept no such target): an ErrorReply;
* the Solution's send stamp is past the deadline (the server's own budget from the target's
  receipt): it is still sent, flagged DEADLINE_MISSED, and its miss is put down to one cause:

  * GC: the garbage collector ran between receipt and send;
  * SOLVER: the target was on time when its solve began, late when it ended, and the solve
    computed for most of its wall time (its CPU time is at least half of it);
  * SCHEDULING: it was already late before its solve (queued behind other work, or the process
    was not running), preempted during the solve, or still on time after the solve and held up
    before its send stamp.

An OK answer on time builds no Python object beyond its Solution's bytes. ``on_answer`` (the
live viewer's relay, the ROS 2 face) gets an ``answer.Answer`` for every streamed target
answered with a Solution (EXPIRED ones included) when it is set.

Not thread-safe: one responder per robot, called from the loop's thread only.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import replace

from pdqik.common.statistics import Percentiles
from pdqik.proto.codec import error_reply_for
from pdqik.proto.errors import InternalServerError, ProtocolError
from pdqik.proto.limits import DEFAULT_MAX_TARGET_AGE_MS
from pdqik.proto.status import WireStatus
from pdqik.server.core.result import result_of_row
from pdqik.server.core.robot import RobotModel
from pdqik.server.core.tracker import Tracker
from pdqik.server.runtime import answer_step as step_
from pdqik.server.runtime.answer import (
    Answer,
    MissCause,
    answer_message,
    beyond_reach_mm,
    expired_message,
    miss_cause,
    missed_message,
    rejected_pose_error,
)
from pdqik.server.runtime.answer_step import AnswerStep
from pdqik.server.runtime.clients import ClientState, ClientTable
from pdqik.server.runtime.compiled_wire import WireCodec
from pdqik.server.runtime.gc_monitor import GcMonitor
from pdqik.server.runtime.intake import TargetIntake
from pdqik.server.runtime.telemetry import Counters, StreamStats
from pdqik.server.runtime.warmup import warm_up

_mono = time.monotonic_ns
_EXPIRED = WireStatus.EXPIRED

Publish = Callable[[bytes], object]
#: Told of every streamed target answered, after its Solution is published and counted. The
#: live viewer's relay is one (viewer_relay.ViewerRelay).
AnswerHook = Callable[[Answer], object]


class Responder:
    """Answers the targets of one robot.

    Args:
        robot: The robot served.
        tracker: What the robot is sent (core/tracker.py: the stream's solver, the search, the
            nearest branch and the motion limits); one per robot, whoever sends the targets.
        deadline_ns: The server's budget from a target's receipt to its send stamp, ns.
        publish_solution: Sends a serialized Solution (e.g. a Zenoh publisher's put).
        publish_error: Sends a serialized ErrorReply.
        gc_monitor: Tells whether a collection ran during a target's life.
        window_s: Length of the percentile windows, s.
        clients: The table of the robot's clients (its cap and idle time); None = the defaults.
        max_age_ms: A streamed target's maximum age when it sets none (Target.max_age_ms 0), ms.

    Attributes:
        take: Takes one received payload (``take(data, receive_ns)``, intake.TargetIntake.take).
        take_too_large: Counts and rejects a payload over the cap (``take_too_large(size)``).
        on_answer: Called with the Answer of every streamed target answered with a Solution,
            EXPIRED ones included (None = nobody listens); not during warm-up.
        live_counters: The counters themselves, updated as targets are answered (read them;
            ``counters()`` is a copy).

    Its statistics (counters, receive-to-publish, age and solve-time windows) are its own: read
    them through ``counters()``, ``window()``, ``stats()``; the loop's tick calls ``rotate``.
    """

    def __init__(
        self,
        robot: RobotModel,
        tracker: Tracker,
        *,
        deadline_ns: int,
        publish_solution: Publish,
        publish_error: Publish,
        gc_monitor: GcMonitor,
        window_s: float = 10.0,
        clients: ClientTable | None = None,
        max_age_ms: float = DEFAULT_MAX_TARGET_AGE_MS,
    ) -> None:
        self.robot = robot
        self.tracker = tracker
        self.solver = tracker.solver
        self.deadline_ns = deadline_ns
        self.max_age_ms = max_age_ms
        self.publish_solution = publish_solution
        self.publish_error = publish_error
        self._gc = gc_monitor
        self.codec = WireCodec(robot)
        self._step = AnswerStep(self.codec, tracker, deadline_ns)
        self._stats = StreamStats(window_s)
        self._step.bind_stats(self._stats.solve_time, self._stats.receive_to_publish, self._stats.age)
        self._counters: Counters = self._stats.counters
        self.live_counters = self._counters  # cleared in place by reset_stats: never replaced
        self._reach_mm = robot.total_length_mm
        self._published = self._step.published  # [0]: when the last publish returned, ns
        self._cause = MissCause.NONE
        self._current: ClientState | None = None  # the client being answered (for abandon)
        self.on_answer: AnswerHook | None = None
        self._start_clients(clients if clients is not None else ClientTable())

    def _start_clients(self, table: ClientTable) -> None:
        self.clients = table
        self._pending = table.pending
        intake = TargetIntake(
            self.robot.robot_id, self.codec, table, self._counters, self.reject, round(self.max_age_ms * 1e6)
        )
        self.take, self.take_too_large = intake.take, intake.take_too_large

    def reset_stats(self, now_ns: int | None = None) -> None:
        """Starts counters and windows afresh (after warm-up)."""
        self._step.settle()
        self._stats.reset(now_ns)
        self._step.bind_stats(self._stats.solve_time, self._stats.receive_to_publish, self._stats.age)

    # -- statistics --------------------------------------------------------------------------
    def counters(self) -> Counters:
        """A copy of the target accounting since start (or since the last reset_stats)."""
        return replace(self._counters)

    @property
    def last_target_ns(self) -> int:
        """time.monotonic_ns() of the last valid streamed target, 0 = none yet."""
        return self._counters.last_target_ns

    @property
    def last_sequence(self) -> int:
        """Sequence of the last answered streamed target (0 before the first)."""
        return self._counters.last_sequence

    def count_queries(self, served: int, busy: int = 0) -> None:
        """Counts one-shot queries answered outside the stream (``busy`` of them BUSY)."""
        self._counters.queries += served
        self._counters.queries_busy += busy

    def rotate(self, now_ns: int) -> None:
        """Moves the percentile windows on and forgets idle clients, once per sub-window of the
        windows (called from the loop's tick: a tick in between costs one compare)."""
        if now_ns < self._stats.next_rotate_ns:
            return
        self._step.settle()
        self._stats.rotate(now_ns)
        self.clients.evict_idle(now_ns)

    def window(self) -> tuple[Percentiles, Percentiles]:
        """(receive-to-publish, solve time) percentiles of the current window, us."""
        self._step.settle()
        return self._stats.window()

    def stats(self) -> dict:
        """Whole-run figures: counters, percentiles (us) and histograms of the latencies."""
        self._step.settle()
        return self._stats.stats()

    # -- the answers -------------------------------------------------------------------------
    def flush(self) -> bool:
        """Answers every client's pending target, in arrival order; True when it answered one.

        If answering raises, that target is left for abandon() (the cycle boundary) and the
        others stay pending. ``on_answer`` is called last for each, once the target is fully
        accounted for, so that an error it raises never answers the target a second time.
        """
        pending = self._pending
        if not pending:
            return False
        c = self._counters
        while pending:
            client = self._current = pending.pop(0)
            payload = self._answer_one(client)
            c.superseded += len(client.skipped)
            if client.receive_ns > c.last_target_ns:  # noqa: PLR1730 - hot path: a compare, not a call
                c.last_target_ns = client.receive_ns
            client.pending = None
            client.skipped.clear()  # reused: the step has copied it into the message
            self._current = None
            hook = self.on_answer
            if payload is not None and hook is not None:
                hook(self._answer_of(client, payload))
        return True

    def answer(self, batch: Sequence[tuple[bytes, int]]) -> bool:
        """take() every (payload, receipt ns) of ``batch`` in arrival order, then flush()."""
        for data, receive_ns in batch:
            self.take(data, receive_ns)
        return self.flush()

    def abandon(self, message: str) -> None:
        """Drops the target being answered after an internal failure, answering it with
        INTERNAL_ERROR. Called at the cycle boundary so that the next poll starts clean."""
        client, self._current = self._current, None
        if client is None or client.pending is None:
            return
        sequence = client.pending
        self._counters.superseded += len(client.skipped)  # skipped for it, before it failed
        client.skipped.clear()
        client.pending = None
        self.reject(InternalServerError(message, sequence=sequence, client_id=client.client_id))

    def reject(self, err: ProtocolError) -> None:
        """Counts a rejected target and publishes its ErrorReply."""
        self._counters.count_rejection(err.status)
        self.publish_error(error_reply_for(self.robot.robot_id, err))

    def _answer_one(self, client: ClientState) -> bytes | None:
        """Answers, publishes and counts one client's pending target; its Solution, or None when
        the solver rejected the target (an ErrorReply went out)."""
        step = self._step
        n_sup = step.load_superseded(client.skipped) if client.skipped else 0
        size = step.answer(step.stream, client.slot, n_sup)
        slow = size <= 0
        if slow:
            size = self._finish(client, size, n_sup)
            if size == 0:
                return None
        payload = step.view[:size].tobytes()  # step.payload(size), without its call
        self.publish_solution(payload)
        self._published[0] = _mono()
        c = self._counters
        c.answered += 1
        c.last_sequence = client.pending or 0  # pending: the sequence being answered
        if slow:
            c.expired += step.record.status == _EXPIRED
            c.count_miss(self._cause)
        return payload

    # -- what the compiled step hands back -------------------------------------------------
    def _finish(self, client: ClientState, size: int, n_sup: int) -> int:
        """The slow paths (see the module docstring): the Solution's length, 0 when rejected."""
        step, rec, slot, s = self._step, self._step.record, client.slot, self._step.stream
        self._cause = MissCause.NONE
        if size == step_.EXPIRE:
            self.tracker.held_row()
            text = expired_message(client.pending or 0, rec.start_ns - rec.origin_ns, rec.max_age_ns)
            return step.check(step.again(s, slot, n_sup, step_.EXPIRED, *_text(text)))
        if size == step_.RESUME:
            self.tracker.resume()
            size = step.again(s, slot, n_sup, step_.RESUMED, None, 0)
        if size == step_.REJECT:
            self.reject(rejected_pose_error(self.codec.target_of(client.slot), rec.code))
            return 0
        message = ""
        if size == step_.MESSAGE:
            message = self._message(client)
            size = step.again(s, slot, n_sup, step_.WITH_MESSAGE, *_text(message))
        if size == step_.LATE:
            gc_ran = self._gc.ran_since(rec.receive_ns)
            wait_ns = rec.start_ns - rec.receive_ns
            self._cause = miss_cause(gc_ran, wait_ns, rec.solve_ns, rec.cpu_ns, self.deadline_ns)
            message = missed_message(rec.late_ns, self.deadline_ns / 1000.0, self._cause, message)
            size = step.again(s, slot, n_sup, step_.MISSED, *_text(message))
        return step.check(size)

    def _message(self, client: ClientState) -> str:
        """What an answer whose status is not OK says (of what was sent, against its target)."""
        rec = self._step.record
        result = result_of_row(rec.code, tuple(self.tracker.row))
        x, y, z = client.slot[0].pose[:3]
        beyond = beyond_reach_mm((x, y, z), self._reach_mm)
        return answer_message(rec.motion, result, self.robot.motion, beyond)

    def _answer_of(self, client: ClientState, payload: bytes) -> Answer:
        """The hook's record of the answer just published."""
        rec = self._step.record
        return Answer(
            self.codec.target_of(client.slot),
            payload,
            WireStatus(rec.status),
            WireStatus(rec.solve_status),
            self._cause if rec.status == WireStatus.DEADLINE_MISSED else MissCause.NONE,
            rec.code,
            rec.motion,
            tuple(self.tracker.row),
            rec.solve_ns,
            rec.send_ns,
            self._published[0] - rec.receive_ns,
        )

    def warm_up(self, solves: int) -> None:
        """Runs the whole answer path ``solves`` times (warmup.warm_up), then starts afresh."""
        warm_up(self, solves)
        self.tracker.reset()
        self._published[0] = 0
        table = self.clients
        self._start_clients(ClientTable(table.max_clients, table.idle_ns, table.yield_ns))
        self.reset_stats()


def _text(message: str) -> tuple[bytes, int]:
    data = message.encode("utf-8")
    return data, len(data)
