"""Answering targets for one robot: decode, supersede, solve, check the deadline, encode, publish.

The transport hands over every payload it queued since the last poll. Each is decoded
and validated; a bad one is answered at once with an ErrorReply naming what is wrong.
Of the valid ones only the newest is solved: the older ones are superseded, and the
Solution lists their sequence numbers so that a client can tell superseded from lost.
A target's deadline is its receipt plus the budget; a late solution is still sent,
flagged DEADLINE_MISSED, and its miss is put down to one cause:

* GC: the garbage collector ran between receipt and send;
* SOLVER: the target was on time when its solve began, late when it ended, and the
  solve computed for most of its wall time (its CPU time is at least half of it);
* SCHEDULING: it was already late before its solve (queued behind other work, or
  the process was not running), preempted during the solve, or still on time after
  the solve and held up before its send stamp.

Not thread-safe: one responder per robot, called from the loop's thread only.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import replace

from pdqik.common.statistics import Percentiles
from pdqik.proto.codec import DecodedTarget, decode_target, encode_target, error_reply_for
from pdqik.proto.errors import InternalServerError, InvalidTargetError, ProtocolError
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.server.core.robot import RobotModel
from pdqik.server.core.solver import IkSolver, SolverOptions, SolveStatus
from pdqik.server.runtime.answer import Answer, MissCause
from pdqik.server.runtime.compiled_wire import WireCodec
from pdqik.server.runtime.gc_monitor import GcMonitor
from pdqik.server.runtime.outcome import SOLVE_TO_WIRE, solve_message
from pdqik.server.runtime.telemetry import Counters, LatencyWindow

_CODE_TO_WIRE = tuple(SOLVE_TO_WIRE.get(s, WireStatus.INTERNAL_ERROR) for s in SolveStatus)
_FIRST_INVALID = SolveStatus.INVALID_NUMBER
_mono = time.monotonic_ns
_cpu = time.thread_time_ns

Publish = Callable[[bytes], object]
#: Told of every streamed target answered, after its Solution is published and counted. The
#: live viewer's relay is one (viewer_relay.ViewerRelay).
AnswerHook = Callable[[Answer], object]

#: Iterations allowed for a target beyond the robot's reach (see Responder._solve_far).
FAR_MAX_ITERATIONS = 20


def _far_options(options: SolverOptions) -> SolverOptions:
    """The stream's solver options with the iteration cap of far targets and no fallbacks."""
    # no fallback (continuation, restoration, restarts) can reach it either
    return replace(
        options,
        max_iterations=min(options.max_iterations, FAR_MAX_ITERATIONS),
        continuation_steps=0,
        restore=False,
        restarts=0,
    )


def miss_cause(gc_ran: bool, wait_ns: int, solve_ns: int, cpu_ns: int, deadline_ns: int) -> MissCause:
    """Why a late answer was late (see the module docstring).

    Args:
        gc_ran: The collector ran between receipt and send.
        wait_ns: Receipt to the start of the solve, ns.
        solve_ns: The solve's wall time, ns.
        cpu_ns: The solve's CPU time, ns.
        deadline_ns: The budget, ns.
    """
    if gc_ran:
        return MissCause.GC
    if wait_ns > deadline_ns:  # late before its solve: queued or not running
        return MissCause.SCHEDULING
    if wait_ns + solve_ns <= deadline_ns:  # on time after its solve: held up afterwards
        return MissCause.SCHEDULING
    return MissCause.SOLVER if 2 * cpu_ns >= solve_ns else MissCause.SCHEDULING


class Responder:
    """Answers the targets of one robot.

    Args:
        robot: The robot served.
        solver: Its streaming solver (warm-started from the previous answer).
        deadline_ns: Budget from receipt to send stamp, ns.
        publish_solution: Sends a serialized Solution (e.g. a Zenoh publisher's put).
        publish_error: Sends a serialized ErrorReply.
        gc_monitor: Tells whether a collection ran during a target's life.
        window_s: Length of the percentile windows, s.

    Attributes:
        on_answer: Called with the Answer of every streamed target answered (None = nobody
            listens); not during warm-up.

    Its statistics (counters, receive-to-publish and solve-time windows) are its own: read
    them through ``counters()``, ``window()``, ``stats()``; the loop's tick calls ``rotate``.
    """

    def __init__(
        self,
        robot: RobotModel,
        solver: IkSolver,
        *,
        deadline_ns: int,
        publish_solution: Publish,
        publish_error: Publish,
        gc_monitor: GcMonitor,
        window_s: float = 10.0,
    ) -> None:
        self.robot = robot
        self.solver = solver
        self.deadline_ns = deadline_ns
        self._deadline_us = deadline_ns / 1000.0
        self.publish_solution = publish_solution
        self.publish_error = publish_error
        self._gc = gc_monitor
        self._window_s = window_s
        self._codec = WireCodec(robot)
        self._far = IkSolver(robot, _far_options(solver.options), build=solver.build_info)
        self._reach_mm = robot.total_length_mm
        self._facts = _Facts(solver)
        self._pending: DecodedTarget | None = None
        self._pending_ns = 0
        self._skipped: list[int] = []
        self.on_answer: AnswerHook | None = None
        self.reset_stats()

    def reset_stats(self, now_ns: int | None = None) -> None:
        """Starts counters and windows afresh (after warm-up)."""
        self._counters = Counters()
        self._receive_to_publish = LatencyWindow(self._window_s, start_ns=now_ns)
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

    def count_queries(self, served: int) -> None:
        """Counts one-shot queries answered outside the stream."""
        self._counters.queries += served

    def rotate(self, now_ns: int) -> None:
        """Moves the percentile windows on (called from the loop's tick)."""
        self._receive_to_publish.rotate(now_ns)
        self._solve_time.rotate(now_ns)

    def window(self) -> tuple[Percentiles, Percentiles]:
        """(receive-to-publish, solve time) percentiles of the current window, us."""
        return self._receive_to_publish.window(), self._solve_time.window()

    def stats(self) -> dict:
        """Whole-run figures: counters, percentiles (us) and histograms of both latencies."""
        c = self._counters
        return {
            "counters": {name: getattr(c, name) for name in c.__slots__ if name != "last_target_ns"},
            "receive_to_publish_us": self._receive_to_publish.total().as_dict(),
            "solve_time_us": self._solve_time.total().as_dict(),
            "histograms": {
                "receive_to_publish": self._receive_to_publish.total_histogram(),
                "solve_time": self._solve_time.total_histogram(),
            },
        }

    # -- the streaming path ------------------------------------------------------------------
    def take(self, data: bytes, receive_ns: int) -> None:
        """Takes one received payload: a bad one is rejected at once, a valid one becomes the
        pending target (superseding the one pending before it).

        Args:
            data: The payload.
            receive_ns: When it was taken from the transport, time.monotonic_ns().
        """
        self._counters.received += 1
        target = self._codec.decode_target(data)
        if target is None:  # not the canonical valid Target: the Python decoder decides
            try:
                target = decode_target(data, expected_robot_id=self.robot.robot_id)
            except ProtocolError as err:
                self._reject(err)
                return
        if self._pending is not None:
            self._skipped.append(self._pending.sequence)
        self._pending, self._pending_ns = target, receive_ns

    def flush(self) -> bool:
        """Solves and answers the pending target, if any; returns True when it answered one.

        If answering raises, the target stays pending for abandon() (the cycle boundary).
        ``on_answer`` is called last, once the target is fully accounted for, so that an
        error it raises is only counted at the cycle boundary and never answers the
        target a second time.
        """
        target = self._pending
        if target is None:
            return False
        skipped = self._skipped
        answer = self._answer_one(target, self._pending_ns, skipped)
        c = self._counters
        c.superseded += len(skipped)
        c.last_target_ns = self._pending_ns
        self._pending = None
        skipped.clear()  # reused: the writer has copied it into the message
        if answer is None:  # rejected by the solver, or answered on time with nobody listening
            return True
        cause = answer.cause
        if cause != MissCause.NONE:
            c.missed += 1
            if cause == MissCause.GC:
                c.missed_gc += 1
            elif cause == MissCause.SOLVER:
                c.missed_solver += 1
            else:
                c.missed_scheduling += 1
        if self.on_answer is not None:
            self.on_answer(answer)
        return True

    def answer(self, batch: Sequence[tuple[bytes, int]]) -> bool:
        """take() every (payload, receipt ns) of ``batch`` in arrival order, then flush()."""
        for data, receive_ns in batch:
            self.take(data, receive_ns)
        return self.flush()

    def abandon(self, message: str) -> None:
        """Drops the pending target after an internal failure, answering it with INTERNAL_ERROR.

        Called at the cycle boundary so that the next poll starts from a clean state.
        """
        target, self._pending = self._pending, None
        self._counters.superseded += len(self._skipped)  # skipped for it, before it failed
        self._skipped.clear()
        if target is not None:
            self._reject(InternalServerError(message, sequence=target.sequence))

    def _reject(self, err: ProtocolError) -> None:
        self._counters.rejected += 1
        self.publish_error(error_reply_for(self.robot.robot_id, err))

    def _answer_one(self, target: DecodedTarget, receive_ns: int, skipped: Sequence[int]) -> Answer | None:
        """Solves, publishes and counts one streamed target.

        Returns:
            Its Answer (receive_to_publish_ns filled in only when on_answer listens), or None
            when the solver rejected the target (an ErrorReply went out).
        """
        payload = self._encode(self.solver, target, receive_ns, skipped)
        if payload is None:
            return None
        self.publish_solution(payload)
        r2p_ns = _mono() - receive_ns
        facts = self._facts
        self._receive_to_publish.record_ns(r2p_ns)
        self._solve_time.record_ns(facts.solve_ns)
        c = self._counters
        c.answered += 1
        c.last_sequence = target.sequence
        if self.on_answer is None and facts.cause == MissCause.NONE:
            return None  # nobody needs the record: the hot path builds none
        return facts.answer(target, payload, r2p_ns)

    # -- shared by streaming and one-shot solves ---------------------------------------------
    def solve(
        self, solver: IkSolver, target: DecodedTarget, receive_ns: int, skipped: Sequence[int] = ()
    ) -> Answer | None:
        """Solves ``target`` with ``solver`` and serializes its Solution (nothing is published).

        Returns None after publishing an ErrorReply when the solver itself rejects the target
        (cannot happen for a target that passed decode_target).
        """
        payload = self._encode(solver, target, receive_ns, skipped)
        return None if payload is None else self._facts.answer(target, payload, 0)

    def _encode(
        self, solver: IkSolver, target: DecodedTarget, receive_ns: int, skipped: Sequence[int]
    ) -> bytes | None:
        """solve() without building its Answer: the payload, the rest left in ``self._facts``."""
        x, y, z = target.pose.position_mm
        beyond_mm = math.sqrt(x * x + y * y + z * z) - self._reach_mm
        far = beyond_mm > 0.0
        t0, c0 = _mono(), _cpu()
        code = self._solve_far(solver, target.pose) if far else solver.solve_raw(target.pose)
        c1, t1 = _cpu(), _mono()
        if code >= _FIRST_INVALID:
            self._reject(
                InvalidTargetError(
                    f"Target sequence {target.sequence}: the solver rejected the pose "
                    f"{target.pose.as_tuple()} (code {code}); send finite numbers and a unit "
                    f"quaternion",
                    sequence=target.sequence,
                )
            )
            return None
        used = self._far if far else solver
        solve_ns = t1 - t0
        status = solve_status = WireStatus.UNREACHABLE if far else _CODE_TO_WIRE[code]
        message = ""
        if status != WireStatus.OK:
            message = solve_message(used.result_of(code), beyond_mm)
        stamp = _mono()
        late_ns = stamp - receive_ns - self.deadline_ns
        cause = MissCause.NONE
        if late_ns > 0:
            cause = self._cause(receive_ns, t0, solve_ns, c1 - c0)
            status = WireStatus.DEADLINE_MISSED
            detail = (
                f"answered {late_ns / 1000:.1f} us after its {self._deadline_us:.0f} us "
                f"deadline (cause: {cause.name.lower()})"
            )
            message = f"{detail}; {message}" if message else detail
        header = (receive_ns, stamp, status, solve_status, solve_ns / 1000.0, self._deadline_us)
        data = self._codec.encode_solution(used.raw_output(), target, header, skipped, message)
        facts = self._facts
        facts.status, facts.solve_status, facts.cause, facts.code = status, solve_status, cause, code
        facts.solver, facts.solve_ns, facts.send_ns = used, solve_ns, stamp
        return data

    def _solve_far(self, solver: IkSolver, pose: Pose) -> int:
        """Best effort for a target beyond reach, in at most FAR_MAX_ITERATIONS iterations.

        The paper's 100 iterations (and the solver's continuation fallback) spend
        milliseconds stretching towards a pose no configuration reaches; a bounded
        solver started from ``solver``'s warm start keeps the loop's rate, and
        ``solver`` then continues from its answer, so successive far targets keep
        stretching the robot towards them.
        """
        far = self._far
        far.reset(solver.configuration)
        code = far.solve_raw(pose)
        if code < _FIRST_INVALID:
            solver.reset(far.configuration)
        return code

    def _cause(self, receive_ns: int, solve_start_ns: int, solve_ns: int, cpu_ns: int) -> MissCause:
        return miss_cause(
            self._gc.ran_since(receive_ns), solve_start_ns - receive_ns, solve_ns, cpu_ns, self.deadline_ns
        )

    # -- warm-up -----------------------------------------------------------------------------
    def warm_up(self, solves: int) -> None:
        """Runs the whole answer path ``solves`` times on a small circle, publishing nothing
        and telling ``on_answer`` nothing, then resets the solver's warm start and the
        statistics."""
        publish_solution, publish_error = self.publish_solution, self.publish_error
        on_answer, self.on_answer = self.on_answer, None  # warm-up answers are not frames
        self.publish_solution = self.publish_error = _discard
        try:
            length = self._reach_mm
            for i in range(solves):
                angle = 2.0 * math.pi * i / max(solves, 1)
                pose = Pose((0.12 * length * math.cos(angle), 0.12 * length * math.sin(angle), 0.9 * length))
                data = encode_target(self.robot.robot_id, i, pose, 0)
                self.answer(((data, _mono()),))
            far = encode_target(self.robot.robot_id, solves, Pose((0.0, 0.0, -2.0 * length)), 0)
            self.answer(((far, _mono()),))  # the far-target path
            self.answer(((b"\xff", _mono()),))  # and the error path
        finally:
            self.publish_solution, self.publish_error = publish_solution, publish_error
            self.on_answer = on_answer
        self.solver.reset()
        self.reset_stats()


class _Facts:
    """What the last solve established, kept in one reused object so that the hot path builds an
    Answer only when someone needs it (the viewer's hook, a miss, a query)."""

    __slots__ = ("cause", "code", "send_ns", "solve_ns", "solve_status", "solver", "status")

    def __init__(self, solver: IkSolver) -> None:
        self.status = self.solve_status = WireStatus.OK
        self.cause = MissCause.NONE
        self.code = self.solve_ns = self.send_ns = 0
        self.solver = solver

    def answer(self, target: DecodedTarget, payload: bytes, receive_to_publish_ns: int) -> Answer:
        """The Answer of the last solve of ``target``."""
        return Answer(
            target,
            payload,
            self.status,
            self.solve_status,
            self.cause,
            self.code,
            self.solver,
            self.solve_ns,
            self.send_ns,
            receive_to_publish_ns,
        )


def _discard(_data: bytes) -> None:
    """A publish function that sends nothing (warm-up)."""
