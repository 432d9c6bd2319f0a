"""Answering targets for one robot: decode, supersede, solve, check the deadline, encode, publish.

The transport hands over every payload it queued since the last poll. Each is decoded
and validated; a bad one is answered at once with an ErrorReply naming what is wrong (and
its client id, when it could be read). Targets are per client (protocol 2, clients.py): of a
client's valid targets only the newest is solved, the older ones are superseded and listed in
that client's Solution, so that a client can tell superseded from lost; one more client than
the cap is answered BUSY, a sequence that does not increase SUPERSEDED.

A target's age starts at its origin, its client send time plus that client's delay floor
(clients.py). One already older than its maximum age (the Target's max_age_ms, or the
server's default) when its turn comes is not solved: it is answered EXPIRED with the
configuration the robot holds (held.py), counted as expired (the link's lateness, not the
server's). The deadline is the server's own budget from the target's receipt to its
Solution's send stamp; a solution stamped later is still sent, flagged DEADLINE_MISSED, and
its miss is put down to one cause:

* GC: the garbage collector ran between receipt and send;
* SOLVER: the target was on time when its solve began, late when it ended, and the
  solve computed for most of its wall time (its CPU time is at least half of it);
* SCHEDULING: it was already late before its solve (queued behind other work, or
  the process was not running), preempted during the solve, or still on time after
  the solve and held up before its send stamp.

Not thread-safe: one responder per robot, called from the loop's thread only.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import replace

from pdqik.common.statistics import LatencyHistogram, Percentiles
from pdqik.proto.codec import DecodedTarget, decode_target, error_reply_for
from pdqik.proto.errors import InternalServerError, ProtocolError, TooLargeError
from pdqik.proto.limits import DEFAULT_MAX_TARGET_AGE_MS, MAX_TARGET_PAYLOAD_BYTES, check_payload_size
from pdqik.proto.status import WireStatus
from pdqik.server.core.result import IkResult
from pdqik.server.core.robot import RobotModel
from pdqik.server.core.solver import SolveStatus
from pdqik.server.core.tracker import Motion, TrackedAnswer, Tracker
from pdqik.server.runtime.answer import Answer, AnswerFacts, MissCause, miss_cause
from pdqik.server.runtime.clients import (
    ClientState,
    ClientTable,
    busy_error,
    out_of_order_error,
    sequence_zero_error,
)
from pdqik.server.runtime.compiled_wire import WireCodec
from pdqik.server.runtime.gc_monitor import GcMonitor
from pdqik.server.runtime.held import held_output
from pdqik.server.runtime.outcome import (
    beyond_reach_mm,
    expired_message,
    motion_message,
    rejected_pose_error,
    solve_message,
    solve_wire_status,
    wire_status,
)
from pdqik.server.runtime.telemetry import Counters, LatencyWindow
from pdqik.server.runtime.warmup import warm_up

_FIRST_INVALID = SolveStatus.INVALID_NUMBER
_mono = time.monotonic_ns
_cpu = time.thread_time_ns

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
        on_answer: Called with the Answer of every streamed target solved (None = nobody
            listens); not during warm-up, not for an expired target.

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
        self._deadline_us = deadline_ns / 1000.0
        self.max_age_ms = max_age_ms
        self._max_age_ns = round(max_age_ms * 1e6)
        self.publish_solution = publish_solution
        self.publish_error = publish_error
        self._gc = gc_monitor
        self._window_s = window_s
        self.codec = WireCodec(robot)
        self._reach_mm = robot.total_length_mm
        self._last_publish_ns = 0
        self._facts = AnswerFacts(self.solver.raw_output())
        self.clients = clients if clients is not None else ClientTable()
        self._current: ClientState | None = None  # the client being answered (for abandon)
        self.on_answer: AnswerHook | None = None
        self.reset_stats()

    def reset_stats(self, now_ns: int | None = None) -> None:
        """Starts counters and windows afresh (after warm-up)."""
        self._counters = Counters()
        self._receive_to_publish = LatencyWindow(self._window_s, start_ns=now_ns)
        self._age = LatencyHistogram()  # whole run only: one bucket increment per answer
        self._solve_time = LatencyWindow(self._window_s, start_ns=now_ns)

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
        """Moves the percentile windows on and forgets idle clients (called from the loop's tick)."""
        self._receive_to_publish.rotate(now_ns)
        self._solve_time.rotate(now_ns)
        self.clients.evict_idle(now_ns)

    def window(self) -> tuple[Percentiles, Percentiles]:
        """(receive-to-publish, solve time) percentiles of the current window, us."""
        return self._receive_to_publish.window(), self._solve_time.window()

    def stats(self) -> dict:
        """Whole-run figures: counters, percentiles (us) and histograms of the latencies."""
        c = self._counters
        r2p, solve = self._receive_to_publish, self._solve_time
        return {
            "counters": {name: getattr(c, name) for name in c.__slots__ if name != "last_target_ns"},
            "receive_to_publish_us": r2p.total().as_dict(),
            "age_at_publish_us": self._age.percentiles().as_dict(),
            "solve_time_us": solve.total().as_dict(),
            "histograms": {
                "receive_to_publish": r2p.total_histogram(),
                "age_at_publish": self._age.sparse(),
                "solve_time": solve.total_histogram(),
            },
        }

    # -- the streaming path ------------------------------------------------------------------
    def take(self, data: bytes, receive_ns: int) -> None:
        """Takes one received payload: a bad one is rejected at once, a valid one becomes its
        client's pending target (superseding the one that client had pending).

        Args:
            data: The payload.
            receive_ns: When it was taken from the transport, time.monotonic_ns().
        """
        self._counters.received += 1
        target = self.codec.decode_target(data) if len(data) <= MAX_TARGET_PAYLOAD_BYTES else None
        if target is None:  # not the canonical valid Target: the Python decoder decides
            try:
                target = decode_target(data, expected_robot_id=self.robot.robot_id)
            except ProtocolError as err:
                self.reject(err)
                return
        clients = self.clients
        client = clients.find(target.client_id)
        if target.sequence == 0:
            self.reject(sequence_zero_error(target))
            return
        if client is None:
            client = clients.admit(target.client_id, receive_ns)
            if client is None:
                self.reject(busy_error(self.robot.robot_id, clients, target))
                return
        elif target.sequence <= client.last_sequence:
            self.reject(out_of_order_error(target, client.last_sequence))
            return
        client.last_sequence, client.last_seen_ns = target.sequence, receive_ns
        max_age = target.max_age_ms
        client.max_age_ns = round(max_age * 1e6) if max_age else self._max_age_ns
        origin = client.origin_of(target.client_send_time_ns, receive_ns)
        if client.pending is None:
            self.clients.pending.append(client)
        else:
            client.skipped.append(client.pending.sequence)
        client.pending, client.receive_ns, client.origin_ns = target, receive_ns, origin

    def take_too_large(self, size: int) -> None:
        """Counts and rejects a payload of ``size`` bytes over the cap, without reading it."""
        self._counters.received += 1
        try:
            check_payload_size(size)
        except TooLargeError as err:
            self.reject(err)
            return
        raise InternalServerError(f"take_too_large({size}) for a payload within the cap; call take()")

    def flush(self) -> bool:
        """Answers every client's pending target, in arrival order; True when it answered one.

        If answering raises, that target is left for abandon() (the cycle boundary) and the
        others stay pending. ``on_answer`` is called last for each, once the target is fully
        accounted for, so that an error it raises never answers the target a second time.
        """
        pending = self.clients.pending
        if not pending:
            return False
        c = self._counters
        while pending:
            client = self._current = pending.pop(0)
            answer = self._answer_one(client)
            c.superseded += len(client.skipped)
            c.last_target_ns = max(c.last_target_ns, client.receive_ns)
            client.pending = None
            client.skipped.clear()  # reused: the writer has copied it into the message
            self._current = None
            if answer is None:  # rejected by the solver, or answered on time with nobody listening
                continue
            c.count_miss(answer.cause)
            if self.on_answer is not None:
                self.on_answer(answer)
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
        target = client.pending
        self._counters.superseded += len(client.skipped)  # skipped for it, before it failed
        client.skipped.clear()
        client.pending = None
        self.reject(InternalServerError(message, sequence=target.sequence, client_id=target.client_id))

    def reject(self, err: ProtocolError) -> None:
        """Counts a rejected target and publishes its ErrorReply."""
        self._counters.count_rejection(err.status)
        self.publish_error(error_reply_for(self.robot.robot_id, err))

    def _answer_one(self, client: ClientState) -> Answer | None:
        """Solves (or expires), publishes and counts one client's pending target.

        Returns:
            Its Answer (receive_to_publish_ns filled in only when needed), or None when the
            solver rejected the target (an ErrorReply went out) or nobody needs the record.
        """
        target = client.pending
        if target is None:  # flush takes only clients with a pending target
            return None
        payload = self._encode(target, client)
        if payload is None:
            return None
        self.publish_solution(payload)
        now = self._last_publish_ns = _mono()
        r2p_ns = now - client.receive_ns
        facts = self._facts
        self._receive_to_publish.record_ns(r2p_ns)
        self._age.record_ns(now - client.origin_ns)
        c = self._counters
        c.answered += 1
        c.last_sequence = target.sequence
        if facts.status == WireStatus.EXPIRED:
            c.expired += 1
        else:
            self._solve_time.record_ns(facts.solve_ns)
        if self.on_answer is None and facts.cause == MissCause.NONE:
            return None  # nobody needs the record: the hot path builds none
        return facts.answer(target, payload, r2p_ns)

    # -- one answer ------------------------------------------------------------------------
    def _solved(self, target: DecodedTarget, t0: int) -> TrackedAnswer:
        """The stream's answer: the tracker's, what the robot is sent."""
        last = self._last_publish_ns
        return self.tracker.answer(target.pose, (t0 - last) / 1e9 if last else None)

    def _encode(self, target: DecodedTarget, job: ClientState) -> bytes | None:
        """The solve step, in one place: expire, solve (the tracker), status, deadline, encode.

        Returns the Solution's payload (the rest is left in ``self._facts``), or None when the
        solver rejected the pose (an ErrorReply went out). ``job`` gives the target's receipt,
        origin, maximum age, superseded sequences and client id bytes.
        """
        t0 = _mono()
        if job.max_age_ns and t0 - job.origin_ns > job.max_age_ns:
            return self._expire(target, job, t0)
        c0 = _cpu()
        code, solve_code, motion, row = self._solved(target, t0)
        c1, t1 = _cpu(), _mono()
        if code >= _FIRST_INVALID:
            self.reject(rejected_pose_error(target, code))
            return None
        solve_ns = t1 - t0
        status, solve_status = wire_status(code, motion), solve_wire_status(solve_code)
        message = ""
        if status != WireStatus.OK:
            result = IkResult(SolveStatus(code), tuple(row))
            message = (
                solve_message(result, beyond_reach_mm(target, self._reach_mm))
                if motion == Motion.ARRIVED
                else motion_message(motion, result, self.robot.motion)
            )
        stamp = _mono()
        late_ns = stamp - job.receive_ns - self.deadline_ns
        cause = MissCause.NONE
        if late_ns > 0:
            cause = self._cause(job.receive_ns, t0, solve_ns, c1 - c0)
            status = WireStatus.DEADLINE_MISSED
            detail = (
                f"sent {late_ns / 1000:.1f} us after its {self._deadline_us:.0f} us deadline "
                f"from receipt (cause: {cause.name.lower()})"
            )
            message = f"{detail}; {message}" if message else detail
        age_us = (t0 - job.origin_ns) / 1000.0
        header = (
            job.receive_ns,
            stamp,
            status,
            solve_status,
            solve_ns / 1000.0,
            self._deadline_us,
            age_us,
            job.max_age_ns / 1e6,
        )
        data = self.codec.encode_solution(row, target, header, job.skipped, message, job.id_bytes)
        facts = self._facts
        facts.status, facts.solve_status, facts.cause, facts.code = status, solve_status, cause, code
        facts.row, facts.solve_ns, facts.send_ns = row, solve_ns, stamp
        return data

    def _expire(self, target: DecodedTarget, job: ClientState, now_ns: int) -> bytes:
        """The EXPIRED Solution of a target older than its maximum age: not solved, the robot
        holds its configuration (held.py); the link's lateness, not a miss of the server."""
        age_ns = now_ns - job.origin_ns
        message = expired_message(target.sequence, age_ns, job.max_age_ns)
        stamp = _mono()
        header = (
            job.receive_ns,
            stamp,
            WireStatus.EXPIRED,
            WireStatus.UNSPECIFIED,
            0.0,
            self._deadline_us,
            age_ns / 1000.0,
            job.max_age_ns / 1e6,
        )
        row = held_output(self.solver, self.tracker.published)
        data = self.codec.encode_solution(row, target, header, job.skipped, message, job.id_bytes)
        facts = self._facts
        facts.status, facts.solve_status, facts.code = WireStatus.EXPIRED, WireStatus.UNSPECIFIED, 0
        facts.cause = MissCause.NONE
        facts.row, facts.solve_ns, facts.send_ns = row, 0, stamp
        return data

    def _cause(self, receive_ns: int, solve_start_ns: int, solve_ns: int, cpu_ns: int) -> MissCause:
        return miss_cause(
            self._gc.ran_since(receive_ns), solve_start_ns - receive_ns, solve_ns, cpu_ns, self.deadline_ns
        )

    def warm_up(self, solves: int) -> None:
        """Runs the whole answer path ``solves`` times (warmup.warm_up), then starts afresh."""
        warm_up(self, solves)
        self.tracker.reset()
        self._last_publish_ns = 0
        table = self.clients
        self.clients = ClientTable(table.max_clients, table.idle_ns, table.yield_ns)
        self.reset_stats()
