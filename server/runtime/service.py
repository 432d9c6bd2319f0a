"""One robot's service on a Zenoh session: its keys, its solver, its counters and its deadlines.

Every receive handle is a Zenoh channel polled with ``try_recv`` from the loop's one
thread: no Python callback threads compete with the loop for the GIL, and the solver (not
thread-safe) is only ever called from that thread. Targets are taken in as soon as the loop
polls (see loop.py), a payload over the cap without being read; queries (queries.py) and the
status report are served at ticks. Every put carries its message's encoding (the publishers
are declared with it).
"""

from __future__ import annotations

import contextlib
import logging
import time

import zenoh

from pdqik.common.statistics import EMPTY, Percentiles
from pdqik.proto import encoding
from pdqik.proto.codec import encode_robot_info, encode_server_status
from pdqik.proto.keys import RobotKeys
from pdqik.proto.limits import MAX_STRING_CHARS, MAX_TARGET_PAYLOAD_BYTES
from pdqik.proto.status import WireStatus
from pdqik.proto.values import SectionInfoValues, ServingInfo, StatusExtras
from pdqik.proto.version import CONTRACT_REVISION
from pdqik.server.core.robot import RobotModel
from pdqik.server.core.solver import SolverOptions, ok_tolerances
from pdqik.server.core.tracker import streaming_tracker
from pdqik.server.runtime.clients import ClientTable
from pdqik.server.runtime.gc_monitor import GcMonitor
from pdqik.server.runtime.one_shot import OneShot
from pdqik.server.runtime.options import ServerOptions
from pdqik.server.runtime.queries import QueryServer
from pdqik.server.runtime.replier import Replier
from pdqik.server.runtime.responder import Responder
from pdqik.server.runtime.single_server import DuplicateWatch, ServerIdentity
from pdqik.server.runtime.telemetry import LatencyWindow, LogLineInputs, format_log_line

_log = logging.getLogger("pdqik.server")
_mono = time.monotonic_ns


def robot_info_bytes(
    robot: RobotModel,
    prefix: str,
    options: ServerOptions | None = None,
    identity: ServerIdentity | None = None,
) -> bytes:
    """The serialized RobotInfo of ``robot`` (the reply of its info queryable): its geometry,
    who serves it, its motion limits and the caps (``options`` None: the defaults)."""
    sections = [
        SectionInfoValues(
            s.length_mm, s.max_bending_rad, s.tendons.count, s.tendons.radius_mm, s.tendons.offset_rad
        )
        for s in robot.sections
    ]
    opts = options or ServerOptions()
    who = identity or ServerIdentity.of_this_process()
    tolerances = ok_tolerances(SolverOptions(), robot.total_length_mm)
    serving = ServingInfo(
        server_id=who.server_id,
        server_host=who.host,
        server_pid=who.pid,
        server_start_unix_ns=who.start_unix_ns,
        max_cable_speed_mm_s=robot.motion.max_cable_speed_mm_s,
        max_bending_speed_rad_s=robot.motion.max_bending_speed_rad_s,
        max_target_payload_bytes=MAX_TARGET_PAYLOAD_BYTES,
        max_string_chars=MAX_STRING_CHARS,
        max_clients=opts.max_clients,
        client_idle_s=opts.client_idle_s,
        deadline_us=opts.deadline_ns / 1000.0,
        stale_after_ms=opts.stale_ms,
        contract_revision=CONTRACT_REVISION,
        max_target_age_ms=opts.max_age_ms,
        ok_position_tolerance_mm=tolerances.position_mm,
        ok_orientation_tolerance_rad=tolerances.orientation_rad,
    )
    return encode_robot_info(
        robot_id=robot.robot_id, name=robot.name, sections=sections, key_prefix=prefix, serving=serving
    )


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
        identity: Who this server process is (RobotInfo, ServerStatus); None = this process now.
        replier: Sends the query replies off the loop thread (None: one of the robot's own).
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
        identity: ServerIdentity | None = None,
        replier: Replier | None = None,
    ) -> None:
        self.robot = robot
        self.options = options
        self.keys = RobotKeys.for_robot(robot.robot_id, options.prefix)
        self._session = session
        self._start_ns = _mono() if start_ns is None else start_ns
        # What the robot is sent: the solver, the search, the nearest branch, the motion limits,
        # with fixed evaluation budgets per answer (the same answers on any machine)
        self.tracker = streaming_tracker(robot, options.deadline_ns)
        self.solver = self.tracker.solver
        self.identity = identity or ServerIdentity.of_this_process()
        keys = self.keys
        # Not express: an express message takes a transmit-queue slot of its own, and a burst
        # then overflows the queue and drops solutions (their superseded lists with them). DROP
        # (Zenoh's default for a put, stated): a put never waits on a subscriber that stopped
        # reading longer than wait_before_drop (zenoh-server.json5), and not at all once its
        # queue is known to be congested.
        drop = zenoh.CongestionControl.DROP
        declare = session.declare_publisher
        self._pub_solution = declare(keys.solution, encoding=encoding.SOLUTION, congestion_control=drop)
        self._pub_error = declare(keys.error, encoding=encoding.ERROR_REPLY, congestion_control=drop)
        self._pub_status = declare(keys.status, encoding=encoding.SERVER_STATUS, congestion_control=drop)
        self.responder = Responder(
            robot,
            self.tracker,
            deadline_ns=options.deadline_ns,
            publish_solution=self._pub_solution.put,
            publish_error=self._pub_error.put,
            gc_monitor=gc_monitor,
            window_s=options.window_s,
            clients=ClientTable(options.max_clients, round(options.client_idle_s * 1e9)),
            max_age_ms=options.max_age_ms,
        )
        # One-shot solves start from what the robot was sent but never move the stream's warm
        # start; each is searched like a far jump, a few starts per tick (one_shot.py)
        self.one_shot = OneShot(
            robot,
            self.responder.codec,
            lambda: self.tracker.published,
            self.responder.reject,
            build=self.solver.build_info,
        )
        self._targets = session.declare_subscriber(
            keys.target, zenoh.handlers.FifoChannel(options.channel_capacity)
        )
        self._try_target = self._targets.try_recv
        self.queries = QueryServer(
            session,
            keys,
            robot_info_bytes(robot, options.prefix, options, self.identity),
            self.one_shot,
            per_tick=options.queries_per_tick,
            budget_ns=round(options.query_budget_us * 1000),
            busy_per_tick=options.busy_queries_per_tick,
            queue_depth=options.query_queue,
            replier=replier,
        )
        self.duplicates = DuplicateWatch(session, keys, self.identity)
        self._token: zenoh.LivelinessToken | None = None
        # Robot i reports i ticks after robot 0, so that no tick encodes every status at once.
        self._next_status_ns = self._start_ns + options.status_period_ns + index * options.period_ns
        self._last_state = WireStatus.STALE
        self.internal_errors = 0
        self._told: set[str] = set()
        self.last_window: tuple[Percentiles, Percentiles] = (EMPTY, EMPTY)

    @property
    def robot_id(self) -> str:
        """The robot served."""
        return self.robot.robot_id

    @property
    def conflict(self) -> str | None:
        """Why this server must stop serving (another server started first), or None."""
        return self.duplicates.conflict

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
            payload = sample.payload
            size = len(payload)  # constant time: a large payload is never copied
            if size <= MAX_TARGET_PAYLOAD_BYTES:
                take(payload.to_bytes(), now)
            else:
                self.responder.take_too_large(size)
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
        self.responder.count_queries(*self.queries.serve())
        self.responder.rotate(now_ns)
        for other in self.duplicates.later - self._told:
            self._told.add(other)
            _log.warning("pdq[%s] also served by %s, which started later: it stops", self.robot_id, other)
        state = WireStatus.OK if self.is_fresh(now_ns) else WireStatus.STALE
        if state != self._last_state:
            self._last_state = state
            message = self.state(now_ns)[1]
            _log.info("pdq[%s] %s%s", self.robot.robot_id, state.name, f": {message}" if message else "")
        if now_ns >= self._next_status_ns:
            self.duplicates.check()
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
            "queries_held_back": self.queries.held_back,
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
            v2=StatusExtras(
                expired=c.expired,
                too_large=c.too_large,
                busy=c.busy,
                queries_busy=c.queries_busy,
                active_clients=r.clients.active(now_ns),
                server_id=self.identity.server_id,
                out_of_order=c.out_of_order,
                server_start_unix_ns=self.identity.start_unix_ns,
            ),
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
