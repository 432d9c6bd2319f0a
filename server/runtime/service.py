"""One robot's service on a Zenoh session: its keys, its solver, its counters and its deadlines.

Every receive handle is a Zenoh FIFO channel polled with ``try_recv`` from the loop's
one thread: no Python callback threads compete with the loop for the GIL, and the
solver (not thread-safe) is only ever called from that thread. Targets are taken in
as soon as the loop polls (see loop.py); queries and the status report are served at
ticks.
"""

from __future__ import annotations

import contextlib
import logging
import time

import zenoh

from pdqik.common.statistics import EMPTY, Percentiles
from pdqik.proto.codec import (
    decode_target,
    encode_robot_info,
    encode_server_status,
    error_reply_for,
)
from pdqik.proto.errors import DecodeError, InvalidTargetError, ProtocolError
from pdqik.proto.keys import RobotKeys
from pdqik.proto.status import WireStatus
from pdqik.proto.values import SectionInfoValues
from pdqik.server.core.robot import RobotModel
from pdqik.server.core.solver import IkSolver, SolverOptions
from pdqik.server.runtime.gc_monitor import GcMonitor
from pdqik.server.runtime.options import ServerOptions
from pdqik.server.runtime.responder import Responder
from pdqik.server.runtime.telemetry import LatencyWindow, LogLineInputs, format_log_line

_log = logging.getLogger("pdqik.server")
_mono = time.monotonic_ns
_QUERY_CAPACITY = 256


def robot_info_bytes(robot: RobotModel, prefix: str) -> bytes:
    """The serialized RobotInfo of ``robot`` (the reply of its info queryable)."""
    sections = [
        SectionInfoValues(
            s.length_mm, s.max_bending_rad, s.tendons.count, s.tendons.radius_mm, s.tendons.offset_rad
        )
        for s in robot.sections
    ]
    return encode_robot_info(robot_id=robot.robot_id, name=robot.name, sections=sections, key_prefix=prefix)


SOLVE_SHARE_OF_DEADLINE = 0.5  # a streamed solve may spend at most this share of its budget
MIN_EVAL_BUDGET = 30  # enough for any path step (2-3 evaluations) and most jumps


def evaluation_budget(solver: IkSolver, deadline_ns: int, samples: int = 500) -> int:
    """Model evaluations that fit in SOLVE_SHARE_OF_DEADLINE of the deadline.

    One evaluation's cost is measured here through the compiled forward kinematics, Python
    call included, which overestimates it and so errs towards a smaller budget.
    """
    x = solver.configuration
    solver.forward_dq(x)
    start = time.perf_counter_ns()
    for _ in range(samples):
        solver.forward_dq(x)
    per_eval_ns = max(1.0, (time.perf_counter_ns() - start) / samples)
    return max(MIN_EVAL_BUDGET, int(SOLVE_SHARE_OF_DEADLINE * deadline_ns / per_eval_ns))


def robot_state(
    now_ns: int, last_target_ns: int, last_sequence: int, stale_ns: int
) -> tuple[WireStatus, str]:
    """A robot's state now: (OK, "") while its targets are fresh, else (STALE, why).

    Args:
        now_ns: Monotonic time now, ns.
        last_target_ns: When the last valid target was taken in, ns; 0 = none yet.
        last_sequence: The sequence of the last answered target.
        stale_ns: No target for longer than this is STALE, ns.
    """
    if last_target_ns == 0:
        return WireStatus.STALE, "no target received yet"
    idle_ns = now_ns - last_target_ns
    if idle_ns > stale_ns:
        return WireStatus.STALE, (
            f"no target for {idle_ns / 1e6:.0f} ms (stale after {stale_ns / 1e6:g} ms); "
            f"holding the configuration of sequence {last_sequence}"
        )
    return WireStatus.OK, ""


class RobotService:
    """Serves one robot under ``<prefix>/<robot id>/...`` on an open session.

    Args:
        session: The open Zenoh session (shared by every robot of the process).
        robot: The robot.
        options: Loop settings.
        gc_monitor: The process's garbage-collector monitor.
        index: Position among the process's robots; staggers the status reports.
        start_ns: time.monotonic_ns() the server started.
    """

    def __init__(
        self,
        session: zenoh.Session,
        robot: RobotModel,
        options: ServerOptions,
        gc_monitor: GcMonitor,
        *,
        index: int = 0,
        start_ns: int | None = None,
    ) -> None:
        self.robot = robot
        self.options = options
        self.keys = RobotKeys.for_robot(robot.robot_id, options.prefix)
        self._session = session
        self._start_ns = _mono() if start_ns is None else start_ns
        probe = IkSolver(robot)
        self.eval_budget = evaluation_budget(probe, options.deadline_ns)
        self.solver = IkSolver(robot, SolverOptions(max_evaluations=self.eval_budget), build=probe.build_info)
        # One-shot solves start from the stream's configuration but must not move its warm start;
        # they have no deadline, so no evaluation budget either.
        self._query_solver = IkSolver(robot, build=probe.build_info)
        self._info = robot_info_bytes(robot, options.prefix)
        keys = self.keys
        # Not express: an express message takes a transmit-queue slot of its own, and a burst
        # then overflows the queue and drops solutions (their superseded lists with them).
        self._pub_solution = session.declare_publisher(keys.solution)
        self._pub_error = session.declare_publisher(keys.error)
        self._pub_status = session.declare_publisher(keys.status)
        self.responder = Responder(
            robot,
            self.solver,
            deadline_ns=options.deadline_ns,
            publish_solution=self._pub_solution.put,
            publish_error=self._pub_error.put,
            gc_monitor=gc_monitor,
            window_s=options.window_s,
        )
        self._targets = session.declare_subscriber(
            keys.target, zenoh.handlers.FifoChannel(options.channel_capacity)
        )
        self._try_target = self._targets.try_recv
        self._info_queries = session.declare_queryable(keys.info, zenoh.handlers.FifoChannel(_QUERY_CAPACITY))
        self._solve_queries = session.declare_queryable(
            keys.solve, zenoh.handlers.FifoChannel(_QUERY_CAPACITY)
        )
        self._token: zenoh.LivelinessToken | None = None
        # Robot i reports i ticks after robot 0, so that no tick encodes every status at once.
        self._next_status_ns = self._start_ns + options.status_period_ns + index * options.period_ns
        self._last_state = WireStatus.STALE
        self.internal_errors = 0
        self.last_window: tuple[Percentiles, Percentiles] = (EMPTY, EMPTY)

    @property
    def robot_id(self) -> str:
        """The robot served."""
        return self.robot.robot_id

    # -- life cycle --------------------------------------------------------------------------
    def warm_up(self) -> None:
        """Runs the answer path options.warmup_solves times (nothing is published)."""
        self.responder.warm_up(self.options.warmup_solves)
        self.responder.reset_stats(_mono())

    def declare_alive(self) -> None:
        """Declares the liveliness token: clients may now send (call after warm_up)."""
        if self._token is None:
            self._token = self._session.liveliness().declare_token(self.keys.alive)

    def withdraw(self) -> None:
        """Undeclares the liveliness token (before the session closes)."""
        token, self._token = self._token, None
        if token is not None:
            token.undeclare()

    # -- the hot path ------------------------------------------------------------------------
    def poll(self) -> bool:
        """Takes in every queued target (within the drain budget) and answers the newest.

        Returns:
            True when at least one target payload was taken in.
        """
        sample = self._try_target()
        if sample is None:
            return False
        try_recv, take = self._try_target, self.responder.take
        end_ns = _mono() + self.options.drain_budget_ns
        while sample is not None:
            now = _mono()
            take(sample.payload.to_bytes(), now)
            if now >= end_ns:
                break
            sample = try_recv()
        self.responder.flush()
        return True

    def recover(self, exc: BaseException) -> None:
        """Cycle-boundary recovery after ``exc`` escaped poll or tick: count, log, reset."""
        self.internal_errors += 1
        if self.internal_errors <= 10 or self.internal_errors % 1000 == 0:
            _log.exception("pdq[%s] internal error #%d: %s", self.robot.robot_id, self.internal_errors, exc)
        # the transport itself may fail: the reply cannot go out either; abandon() cleared the
        # pending target before replying, so the state is clean
        with contextlib.suppress(Exception):
            self.responder.abandon(
                f"internal server error: {type(exc).__name__}: {exc}; "
                f"the target was dropped, send the next one"
            )

    # -- tick work ---------------------------------------------------------------------------
    def on_tick(self, now_ns: int, tick_lateness: LatencyWindow, ticks_skipped: int) -> None:
        """Serves queries, rotates windows, reports state changes and the periodic status.

        Allocates nothing unless there is something to report (a query, a state
        change, the status due).
        """
        self.serve_queries()
        self.responder.rotate(now_ns)
        state = WireStatus.OK if self.is_fresh(now_ns) else WireStatus.STALE
        if state != self._last_state:
            self._last_state = state
            message = self.state(now_ns)[1]
            _log.info("pdq[%s] %s%s", self.robot.robot_id, state.name, f": {message}" if message else "")
        if now_ns >= self._next_status_ns:
            self._next_status_ns += self.options.status_period_ns
            if self._next_status_ns <= now_ns:  # fell behind: keep the phase, skip the backlog
                self._next_status_ns = now_ns + self.options.status_period_ns
            self._pub_status.put(self.status_bytes(now_ns, tick_lateness.window(), ticks_skipped))

    def state(self, now_ns: int) -> tuple[WireStatus, str]:
        """(OK, "") while targets are fresh, else (STALE, why); the last configuration is held."""
        r = self.responder
        return robot_state(now_ns, r.last_target_ns, r.last_sequence, self.options.stale_ns)

    def is_fresh(self, now_ns: int) -> bool:
        """True when the robot had a valid target within the stale time."""
        last = self.responder.last_target_ns
        return last != 0 and now_ns - last <= self.options.stale_ns

    def stats(self) -> dict:
        """Whole-run figures of this robot: the responder's, internal errors and the deadline."""
        return {
            **self.responder.stats(),
            "internal_errors": self.internal_errors,
            "deadline_us": self.options.deadline_ns / 1000.0,
        }

    def status_bytes(self, now_ns: int, tick: Percentiles, ticks_skipped: int) -> bytes:
        """The serialized ServerStatus of this robot now."""
        r, c = self.responder, self.responder.counters()
        state, message = self.state(now_ns)
        r2p, solve = r.window()
        self.last_window = (r2p, solve)
        span_s = min(self.options.window_s, max(1e-9, (now_ns - self._start_ns) / 1e9))
        return encode_server_status(
            robot_id=self.robot.robot_id,
            server_time_ns=now_ns,
            uptime_s=(now_ns - self._start_ns) / 1e9,
            state=state,
            received=c.received,
            answered=c.answered,
            superseded=c.superseded,
            rejected=c.rejected,
            missed=c.missed,
            receive_to_publish=r2p,
            solve_time=solve,
            tick_lateness=tick,
            rate_hz=r2p.count / span_s,
            last_sequence=c.last_sequence,
            message=message,
            missed_gc=c.missed_gc,
            missed_solver=c.missed_solver,
            missed_scheduling=c.missed_scheduling,
            queries=c.queries,
            ticks_skipped=ticks_skipped,
            deadline_us=self.options.deadline_ns / 1000.0,
            stale_after_ms=self.options.stale_ms,
        )

    def log_line(self, now_ns: int, tick: Percentiles) -> str:
        """The compact log line (uses the percentiles of the last status report)."""
        r2p, solve = self.last_window
        return format_log_line(
            LogLineInputs(
                self.robot.robot_id,
                (now_ns - self._start_ns) / 1e9,
                self.state(now_ns)[0].name,
                self.responder.counters(),
                r2p,
                solve,
                tick,
            )
        )

    # -- queries -----------------------------------------------------------------------------
    def serve_queries(self) -> int:
        """Answers the queued info and solve queries; returns how many."""
        served = 0
        query = self._info_queries.try_recv()
        while query is not None:
            try:
                query.reply(self.keys.info, self._info)
            finally:
                query.drop()
            served += 1
            query = self._info_queries.try_recv()
        query = self._solve_queries.try_recv()
        while query is not None:
            try:
                self._answer_solve(query)
            finally:
                query.drop()
            served += 1
            query = self._solve_queries.try_recv()
        self.responder.count_queries(served)
        return served

    def _answer_solve(self, query: zenoh.Query) -> None:
        receive_ns = _mono()
        payload = query.payload
        try:
            if payload is None:
                raise DecodeError(
                    "solve query without a payload; send a serialized Target as the query payload"
                )
            target = decode_target(payload.to_bytes(), expected_robot_id=self.robot.robot_id)
        except ProtocolError as err:
            query.reply_err(error_reply_for(self.robot.robot_id, err))
            return
        solver = self._query_solver
        solver.reset(self.solver.configuration)
        answer = self.responder.solve(solver, target, receive_ns)
        if answer is None:  # the solver refused the pose; the ErrorReply went to the error key
            query.reply_err(
                error_reply_for(
                    self.robot.robot_id,
                    InvalidTargetError(
                        f"Target sequence {target.sequence} was refused by the solver; see the "
                        f"ErrorReply on {self.keys.error}",
                        sequence=target.sequence,
                    ),
                )
            )
            return
        query.reply(self.keys.solve, answer.payload)
