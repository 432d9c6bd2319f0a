"""The server's ROS 2 face over rmw_zenoh: ROS 2 nodes on rmw_zenoh steer and watch a robot with no
bridge process, through the server's own Zenoh session (the format: proto/ros2/rmw_zenoh.py).

A ``Ros2Face`` stands in for its robot's service in the loop (it is a ``loop.Served``):

* ``poll`` first takes the PoseStamped samples queued on ``<ns>/target`` (a FifoChannel, at most
  ``targets_per_poll`` per poll, each refused by its length before it is read when over 1 KiB),
  turns each into a Target of its own client (``ros2-zenoh``; metres to mm, a pose in another
  frame than the base frame refused) and hands it to the responder like any target; then the
  service polls its own targets, and one flush answers both;
* its ``on_answer`` (the responder's hook, after the viewer's relay when both are on) publishes
  every streamed answer of the robot, whoever sent its target: joint_states, cable_states and
  tip_pose with every answer, /tf with every ``tf_every``-th; each message is a fixed layout
  filled in place (cdr.py), each put non-blocking (congestion control DROP, priority DATA_LOW so
  that it never queues before a Solution);
* ``on_tick`` publishes /diagnostics at the status rate (the robot's state, its counters, the
  last answer's status and the face's own counters and cost).

A header's stamp is the answered PoseStamped's stamp (ROS's stamp propagation: ``now - stamp`` is
the whole latency), or the wall clock at the answer for a target that did not come from ROS.
"""

from __future__ import annotations

import logging
import time
from collections import deque
from typing import cast

import zenoh

from pdqik.common.statistics import LatencyHistogram
from pdqik.proto.codec import encode_target
from pdqik.proto.errors import InvalidTargetError, ProtocolError
from pdqik.proto.limits import MAX_TARGET_PAYLOAD_BYTES
from pdqik.proto.ros2 import cdr
from pdqik.proto.ros2.messages import (
    DiagnosticLevel,
    DiagnosticStatusValue,
    RobotState,
    RosTime,
    diagnostic_level,
    pose_from_ros,
)
from pdqik.proto.ros2.names import Topic
from pdqik.proto.ros2.rmw_zenoh import AttachmentCounter, topic_key
from pdqik.proto.status import WireStatus
from pdqik.server.core.tendons import Cables
from pdqik.server.runtime.answer import Answer
from pdqik.server.runtime.responder import AnswerHook
from pdqik.server.runtime.ros2_options import Ros2FaceOptions
from pdqik.server.runtime.service import RobotService
from pdqik.server.runtime.telemetry import LatencyWindow

_log = logging.getLogger("pdqik.server")
_mono = time.monotonic_ns
_wall = time.time_ns
#: The client id of the targets that come from ROS (one per robot: each robot has its own table).
CLIENT_ID = "ros2-zenoh"
#: Stamps kept for answers still to come (targets queued or pending in the responder).
_STAMPS_KEPT = 64


class _Publisher:
    """One rmw_zenoh publication: its Zenoh publisher and its attachments."""

    __slots__ = ("_counter", "_put", "publisher", "sent")

    def __init__(self, session: zenoh.Session, domain_id: int, topic: Topic) -> None:
        pub = session.declare_publisher(
            topic_key(domain_id, topic),
            congestion_control=zenoh.CongestionControl.DROP,
            priority=zenoh.Priority.DATA_LOW,
        )
        self.publisher = pub
        self._put = pub.put
        self._counter = AttachmentCounter()
        self.sent = 0

    def put(self, payload: bytes, now_ns: int) -> None:
        self._put(payload, attachment=self._counter.next(now_ns))
        self.sent += 1


class Ros2Face:
    """One robot's rmw_zenoh face; the loop polls and ticks it in place of its service.

    Args:
        session: The server's Zenoh session.
        service: The robot's service (it keeps serving its own keys).
        options: The face's settings.
    """

    def __init__(self, session: zenoh.Session, service: RobotService, options: Ros2FaceOptions) -> None:
        self.service = service
        self.options = options
        robot = service.robot
        self.naming = naming = options.naming(robot.robot_id)
        n = robot.n_sections
        self._cable_model = Cables(robot)
        self._lengths = robot.lengths_mm()
        self._responder = service.responder
        self._joints = cdr.joint_state_layout(naming.base_frame, naming.joint_names(n))
        counts = tuple(s.tendons.count for s in robot.sections)
        self._cables = cdr.joint_state_layout(naming.base_frame, naming.cable_names(counts))
        self._tip = cdr.pose_stamped_layout(naming.base_frame)
        self._tf = cdr.tf_message_layout(naming.tf_frames(n))
        d = options.domain_id
        self._pub = {t.name: _Publisher(session, d, t) for t in naming.topics()[1:]}
        self._targets = session.declare_subscriber(
            topic_key(d, naming.target, any_hash=True), zenoh.handlers.FifoChannel(options.channel_capacity)
        )
        self._try_target = self._targets.try_recv
        self._sequence = 0
        self._stamps: deque[tuple[int, RosTime]] = deque(maxlen=_STAMPS_KEPT)
        self._previous: AnswerHook | None = None
        self._answers = 0
        self._last_status = WireStatus.UNSPECIFIED
        self._last_refusal = ""
        self.counts = {"received": 0, "forwarded": 0, "refused": 0, "answers_published": 0}
        self._cost = LatencyHistogram()
        self._cost_window = LatencyWindow(10.0)
        self._next_diagnostics_ns = 0

    # -- what the loop calls (loop.Served) -------------------------------------------------------
    @property
    def robot_id(self) -> str:
        """The robot served."""
        return self.service.robot_id

    @property
    def conflict(self) -> str | None:
        """The service's conflict (another server serves the robot), or None."""
        return self.service.conflict

    def attach(self) -> None:
        """Hooks the face into the responder, after whatever hook it has (the viewer's relay)."""
        self._previous = self._responder.on_answer
        self._responder.on_answer = self.on_answer

    def poll(self) -> bool:
        """Takes in the ROS targets, then the service's own; one flush answers both."""
        taken = self._take_ros_targets()
        served = self.service.poll()
        if taken and not served:
            self._responder.flush()
        return taken or served

    def on_tick(self, now_ns: int, tick_lateness: LatencyWindow, ticks_skipped: int) -> None:
        """The service's tick, then /diagnostics when due (at the status rate)."""
        self.service.on_tick(now_ns, tick_lateness, ticks_skipped)
        self._cost_window.rotate(now_ns)
        if now_ns >= self._next_diagnostics_ns:
            self._next_diagnostics_ns = now_ns + self.service.options.status_period_ns
            self._pub[self.naming.diagnostics.name].put(self.diagnostics_bytes(now_ns), _wall())

    def is_fresh(self, now_ns: int) -> bool:
        """The service's freshness."""
        return self.service.is_fresh(now_ns)

    def recover(self, exc: BaseException) -> None:
        """The service's recovery."""
        self.service.recover(exc)

    def log_line(self, now_ns: int, tick) -> str:
        """The service's log line."""
        return self.service.log_line(now_ns, tick)

    def stats(self) -> dict:
        """The service's figures, and the face's under ``ros2_zenoh``."""
        return {**self.service.stats(), "ros2_zenoh": self.face_stats()}

    def matched(self) -> bool:
        """True when every publication of the face has a subscriber (for tests and tools)."""
        # zenoh's stub types matching_status as a bool; it is a MatchingStatus
        return all(
            cast(zenoh.MatchingStatus, p.publisher.matching_status).matching for p in self._pub.values()
        )

    def face_stats(self) -> dict:
        """The face's counters and its cost per answer published (us)."""
        return {
            **self.counts,
            "published": {name: pub.sent for name, pub in self._pub.items()},
            "publish_cost_us": self._cost.percentiles().as_dict(),
            "last_refusal": self._last_refusal,
        }

    # -- targets in ------------------------------------------------------------------------------
    def _take_ros_targets(self) -> bool:
        took = False
        for _ in range(self.options.targets_per_poll):
            sample = self._try_target()
            if sample is None:
                break
            took = True
            self.counts["received"] += 1
            payload = sample.payload
            try:
                cdr.check_pose_stamped_size(len(payload))  # before it is copied
                data = self._target_of(payload.to_bytes())
            except ProtocolError as err:
                self._refuse(str(err))
                continue
            self._responder.take(data, _mono())
            self.counts["forwarded"] += 1
        return took

    def _target_of(self, data: bytes) -> bytes:
        """The Target payload of one PoseStamped (its stamp kept for the answer)."""
        value = cdr.decode_pose_stamped(data)
        if value.frame_id not in ("", self.naming.base_frame):
            raise InvalidTargetError(
                f"PoseStamped in frame {value.frame_id!r}: targets must be in the robot's base frame "
                f"{self.naming.base_frame!r} (or ''); transform it first (tf2)"
            )
        self._sequence += 1
        payload = encode_target(self.robot_id, self._sequence, pose_from_ros(value), 0, CLIENT_ID)
        if len(payload) > MAX_TARGET_PAYLOAD_BYTES:  # cannot happen for a fixed client id
            raise InvalidTargetError(f"the Target of a PoseStamped has {len(payload)} bytes")
        self._stamps.append((self._sequence, value.stamp))
        return payload

    def _refuse(self, why: str) -> None:
        self.counts["refused"] += 1
        self._last_refusal = why
        if self.counts["refused"] <= 10 or self.counts["refused"] % 1000 == 0:
            _log.warning("pdq[%s] ROS 2 target refused (#%d): %s", self.robot_id, self.counts["refused"], why)

    # -- answers out -----------------------------------------------------------------------------
    def on_answer(self, answer: Answer) -> None:
        """Publishes one answer (after the previous hook); never raises into the responder's count."""
        if self._previous is not None:
            self._previous(answer)
        t0 = _mono()
        now = _wall()
        result = answer.result()
        config = result.configuration()
        state = RobotState(
            config[0::2],
            config[1::2],
            self._cable_model.displacements_mm(config),
            result.tip_position_mm,
            result.tip_orientation_wxyz,
        )
        stamp = self._stamp_of(answer, now)
        pub, names = self._pub, self.naming
        pub[names.joint_states.name].put(self._joints.encode(stamp, state.joint_positions()), now)
        pub[names.cable_states.name].put(self._cables.encode(stamp, state.cable_positions_m()), now)
        pub[names.tip_pose.name].put(self._tip.encode(stamp, state.tip_doubles()), now)
        if self._answers % self.options.tf_every == 0:
            pub[names.tf.name].put(self._tf.encode(stamp, state.tf_doubles(self._lengths)), now)
        self._answers += 1
        self._last_status = answer.status
        self.counts["answers_published"] += 1
        cost = _mono() - t0
        self._cost.record_ns(cost)
        self._cost_window.record_ns(cost)

    def _stamp_of(self, answer: Answer, now_ns: int) -> RosTime:
        target = answer.target
        if target.client_id != CLIENT_ID:
            return RosTime.from_ns(now_ns)
        stamps = self._stamps
        while stamps and stamps[0][0] < target.sequence:  # superseded: never answered
            stamps.popleft()
        if stamps and stamps[0][0] == target.sequence:
            stamp = stamps.popleft()[1]
            return stamp if not stamp.is_zero else RosTime.from_ns(now_ns)
        return RosTime.from_ns(now_ns)

    def diagnostics_bytes(self, now_ns: int) -> bytes:
        """The DiagnosticArray of the robot now: its state, the last answer's status, counters."""
        state, message = self.service.state(now_ns)
        c = self._responder.counters()
        level = diagnostic_level(state)
        if state == WireStatus.OK and self._last_status != WireStatus.OK:
            level = max(level, diagnostic_level(self._last_status))
            message = f"last answer {self._last_status.name}"
        cost = self._cost_window.window()
        values = (
            ("state", state.name),
            ("last_answer_status", self._last_status.name),
            *(
                (k, str(getattr(c, k)))
                for k in ("received", "answered", "superseded", "rejected", "missed", "expired")
            ),
            ("ros2_targets_received", str(self.counts["received"])),
            ("ros2_targets_refused", str(self.counts["refused"])),
            ("ros2_last_refusal", self._last_refusal),
            ("ros2_publish_cost_p50_us", f"{cost.p50_us:.1f}"),
            ("ros2_publish_cost_p99_us", f"{cost.p99_us:.1f}"),
        )
        status = DiagnosticStatusValue(
            DiagnosticLevel(level), f"pdq/{self.robot_id}", message or state.name, self.robot_id, values
        )
        return cdr.encode_diagnostic_array(RosTime.from_ns(_wall()), "", (status,))


def start_faces(
    session: zenoh.Session, services: list[RobotService], options: Ros2FaceOptions
) -> list[Ros2Face]:
    """One face per service when the face is enabled (none otherwise); attach each after the viewer."""
    if not options.enabled:
        return []
    return [Ros2Face(session, s, options) for s in services]
