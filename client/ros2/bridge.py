"""The DDS bridge of ``pdq-ros2``: one robot's ROS 2 face over Cyclone DDS, a client of the server.

PoseStamped samples on ``rt<ns>/target`` (a Cyclone listener, on Cyclone's thread) become
targets of this bridge's RobotClient (metres to mm; a pose in another frame than the base frame,
or not finite, is refused and counted). Each Solution to them (on Zenoh's thread) goes out at once
on the best-effort stream: joint_states, cable_states, tip_pose, stamped with the answered
PoseStamped's stamp. What is reliable (a write that may wait for a reader: /tf every
``tf_every``-th answer, /diagnostics with every ServerStatus) and the recording are handed to the
bridge's worker thread through a bounded queue (the oldest dropped and counted when full), so
that neither Zenoh's nor Cyclone's thread ever waits on a reader or the disk.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from cyclonedds.core import Listener
from cyclonedds.sub import DataReader

from pdqik.client.connection import ClientOptions, RobotClient
from pdqik.client.errors import ClientError
from pdqik.client.ros2 import dds_types as msg
from pdqik.client.ros2.dds import Discovery, open_participant, reader, writer
from pdqik.client.ros2.recorder import BagRecorder
from pdqik.client.solution import Solution
from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.errors import ProtocolError
from pdqik.proto.ros2 import cdr
from pdqik.proto.ros2.messages import (
    DiagnosticLevel,
    DiagnosticStatusValue,
    PoseStampedValue,
    RobotState,
    RosTime,
    diagnostic_level,
    pose_from_ros,
)
from pdqik.proto.ros2.names import RosNaming
from pdqik.proto.status import wire_status
from pdqik.proto.transport import TransportOptions

_log = logging.getLogger("pdqik.client")
#: Jobs the worker may have queued (reliable writes, recording); beyond, the oldest is dropped.
WORK_QUEUE = 4096
#: Stamps kept for targets not yet answered.
STAMPS_KEPT = 1024


class BridgeError(ClientError):
    """The bridge cannot start (no server, DDS refused, the recording cannot be written)."""


@dataclass(frozen=True, slots=True)
class BridgeOptions:
    """What the bridge serves and how.

    Attributes:
        robot_id: The robot.
        naming: Its ROS names.
        domain_id: ROS domain id.
        discovery: DDS discovery range.
        transport: Zenoh settings of the bridge's client.
        tf_every: /tf with every Nth answer.
        record: An MCAP file to record the session into, or None.
        server_timeout_s: How long to wait for the server, s.
    """

    robot_id: str
    naming: RosNaming
    domain_id: int = 0
    discovery: Discovery = Discovery.LOCALHOST
    transport: TransportOptions = field(default_factory=lambda: TransportOptions(role="client"))
    tf_every: int = 10
    record: Path | None = None
    server_timeout_s: float = 5.0


class Ros2Bridge:
    """Runs one robot's DDS face until close()."""

    def __init__(self, options: BridgeOptions) -> None:
        self.options = options
        self.naming = options.naming
        self.counts = {
            k: 0 for k in ("received", "refused", "forwarded", "answered", "tf", "diagnostics", "dropped")
        }
        self.last_refusal = ""
        self._stamps: dict[int, RosTime] = {}
        self._jobs: deque[Callable[[], None]] = deque(maxlen=WORK_QUEUE)
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._answers = 0
        self._last_status = 0
        self.client = RobotClient(
            ClientOptions(options.robot_id, transport=options.transport),
            on_solution=self._on_solution,
            on_status=self._on_status,
        )
        try:
            self._start(options)
        except BaseException:
            self.client.close()
            raise

    def _start(self, options: BridgeOptions) -> None:
        """Waits for the server, asks for the robot, opens the recording and the DDS entities."""
        naming = self.naming
        self.client.wait_for_server(options.server_timeout_s)
        info = self.client.info()
        n = len(info.sections)
        self._lengths = tuple(s.length_mm for s in info.sections)
        self._joint_names = naming.joint_names(n)
        self._cable_names = naming.cable_names(tuple(s.cable_count for s in info.sections))
        self._frames = naming.tf_frames(n)
        self._layouts = {
            naming.joint_states.name: cdr.joint_state_layout(naming.base_frame, self._joint_names),
            naming.cable_states.name: cdr.joint_state_layout(naming.base_frame, self._cable_names),
            naming.tip_pose.name: cdr.pose_stamped_layout(naming.base_frame),
            naming.tf.name: cdr.tf_message_layout(self._frames),
        }
        self.recorder = BagRecorder(options.record, naming.topics()) if options.record else None
        self._domain, self._dp = open_participant(options.domain_id, options.discovery)
        dp = self._dp
        self._w_joints = writer(dp, naming.joint_states, msg.JointState)
        self._w_cables = writer(dp, naming.cable_states, msg.JointState)
        self._w_tip = writer(dp, naming.tip_pose, msg.PoseStamped)
        self._w_tf = writer(dp, naming.tf, msg.TFMessage)
        self._w_diag = writer(dp, naming.diagnostics, msg.DiagnosticArray)
        self._reader = reader(
            dp, naming.target, msg.PoseStamped, Listener(on_data_available=self._on_targets)
        )
        self._worker = threading.Thread(target=self._work, name="pdq-ros2-worker", daemon=True)
        self._worker.start()

    # -- targets in (Cyclone's thread) ----------------------------------------------------------
    def _on_targets(self, dds_reader: DataReader) -> None:
        for sample in dds_reader.take(N=64):
            if not isinstance(sample, msg.PoseStamped):  # an InvalidSample: a writer went away
                continue
            self.counts["received"] += 1
            h, p = sample.header, sample.pose
            value = PoseStampedValue(
                h.stamp.ros(),
                h.frame_id,
                (p.position.x, p.position.y, p.position.z),
                (p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w),
            )
            if self.recorder is not None:
                self._queue(self._record_job(self.naming.target.name, time.time_ns(), sample.serialize()))
            try:
                if value.frame_id not in ("", self.naming.base_frame):
                    raise ProtocolError(
                        f"PoseStamped in frame {value.frame_id!r}: targets must be in the robot's base "
                        f"frame {self.naming.base_frame!r} (or ''); transform it first (tf2)"
                    )
                pose = pose_from_ros(value)
                seq = self.client.last_sequence + 1
                self._stamps[seq] = value.stamp
                self.client.send_target(pose)
            except ProtocolError as err:
                self._refuse(str(err))
                continue
            self.counts["forwarded"] += 1
            if len(self._stamps) > STAMPS_KEPT:  # answers that never came (lost in transport)
                for old in [s for s in self._stamps if s < seq - STAMPS_KEPT]:
                    self._stamps.pop(old, None)

    def _refuse(self, why: str) -> None:
        self.counts["refused"] += 1
        self.last_refusal = why
        if self.counts["refused"] <= 10 or self.counts["refused"] % 1000 == 0:
            _log.warning("ROS 2 target refused (#%d): %s", self.counts["refused"], why)

    # -- answers out (Zenoh's thread) -----------------------------------------------------------
    def _on_solution(self, sol: Solution) -> None:
        for old in sol.superseded_sequences:
            self._stamps.pop(old, None)
        stamp = self._stamps.pop(sol.sequence, None) or RosTime.now()
        if stamp.is_zero:
            stamp = RosTime.now()
        state = RobotState(
            sol.theta_rad,
            sol.phi_rad,
            sol.cable_displacement_mm,
            sol.tip_position_mm,
            sol.tip_orientation_wxyz,
        )
        header = msg.Header(msg.Time.of(stamp), self.naming.base_frame)
        joints, cables, tip = state.joint_positions(), state.cable_positions_m(), state.tip_doubles()
        self._w_joints.write(msg.JointState(header, list(self._joint_names), list(joints)))
        self._w_cables.write(msg.JointState(header, list(self._cable_names), list(cables)))
        self._w_tip.write(msg.PoseStamped(header, msg.Pose(msg.Point(*tip[:3]), msg.Quaternion(*tip[3:]))))
        self.counts["answered"] += 1
        self._last_status = sol.status
        send_tf = self._answers % self.options.tf_every == 0
        self._answers += 1
        if send_tf:
            self._queue(lambda: self._write_tf(stamp, state))
        if self.recorder is not None:
            now, names = time.time_ns(), self.naming
            for topic, values in (
                (names.joint_states, joints),
                (names.cable_states, cables),
                (names.tip_pose, tip),
            ):
                self._queue(
                    self._record_job(topic.name, now, self._layouts[topic.name].encode(stamp, values))
                )

    def _on_status(self, status: pb.ServerStatus) -> None:
        self._queue(lambda: self._write_diagnostics(status))

    # -- the worker thread ---------------------------------------------------------------------
    def _queue(self, job: Callable[[], None]) -> None:
        if len(self._jobs) == self._jobs.maxlen:
            self.counts["dropped"] += 1
        self._jobs.append(job)
        self._wake.set()

    def _work(self) -> None:
        while not self._stop.is_set():
            self._wake.wait(0.1)
            self._wake.clear()
            self._drain()

    def _drain(self) -> None:
        jobs = self._jobs
        while jobs:
            try:
                jobs.popleft()()
            except Exception:  # one failed write must not end the bridge: count and log it
                _log.exception("pdq-ros2: a reliable write or a recording failed")

    def _record_job(self, topic: str, time_ns: int, payload: bytes) -> Callable[[], None]:
        recorder = self.recorder
        return lambda: recorder.write(topic, time_ns, payload) if recorder is not None else None

    def _write_tf(self, stamp: RosTime, state: RobotState) -> None:
        values = state.tf_doubles(self._lengths)
        transforms = []
        for k, (parent, child) in enumerate(self._frames):
            v = values[7 * k : 7 * k + 7]
            transforms.append(
                msg.TransformStamped(
                    msg.Header(msg.Time.of(stamp), parent),
                    child,
                    msg.Transform(msg.Vector3(*v[:3]), msg.Quaternion(*v[3:])),
                )
            )
        self._w_tf.write(msg.TFMessage(transforms))
        self.counts["tf"] += 1
        if self.recorder is not None:
            self.recorder.write(
                self.naming.tf.name, time.time_ns(), self._layouts[self.naming.tf.name].encode(stamp, values)
            )

    def diagnostic(self, status: pb.ServerStatus) -> DiagnosticStatusValue:
        """The bridge's DiagnosticStatus of one ServerStatus: the server's state and counters, the
        last answer's status and the bridge's own counters."""
        state = wire_status(status.state)
        last = wire_status(self._last_status)
        level = diagnostic_level(state)
        message = status.message or state.name
        if state.name == "OK" and self._last_status and last.name != "OK":
            level, message = max(level, diagnostic_level(last)), f"last answer {last.name}"
        values = (
            ("state", state.name),
            ("last_answer_status", last.name),
            *(
                (k, str(getattr(status, k)))
                for k in ("received", "answered", "superseded", "rejected", "missed")
            ),
            ("receive_to_publish_p99_us", f"{status.receive_to_publish.p99_us:.1f}"),
            *((f"ros2_{k}", str(v)) for k, v in self.counts.items()),
            ("ros2_last_refusal", self.last_refusal),
        )
        return DiagnosticStatusValue(
            DiagnosticLevel(level), f"pdq/{self.options.robot_id}", message, self.options.robot_id, values
        )

    def _write_diagnostics(self, status: pb.ServerStatus) -> None:
        value = self.diagnostic(status)
        now = RosTime.now()
        kvs = [msg.KeyValue(k, v) for k, v in value.values]
        dds_status = msg.DiagnosticStatus(int(value.level), value.name, value.message, value.hardware_id, kvs)
        self._w_diag.write(msg.DiagnosticArray(msg.Header(msg.Time.of(now), ""), [dds_status]))
        self.counts["diagnostics"] += 1
        if self.recorder is not None:
            self.recorder.write(
                self.naming.diagnostics.name, now.to_ns(), cdr.encode_diagnostic_array(now, "", (value,))
            )

    # -- life cycle ------------------------------------------------------------------------------
    def stats(self) -> dict:
        """The bridge's counters and its client's accounting."""
        return {
            "robot_id": self.options.robot_id,
            "namespace": self.naming.namespace,
            "domain_id": self.options.domain_id,
            **self.counts,
            "last_refusal": self.last_refusal,
            "client": self.client.accounting(),
            "recorded_messages": self.recorder.messages if self.recorder is not None else 0,
        }

    def close(self) -> Path | None:
        """Stops the worker (after its queue), closes the client and the recording; returns the
        recording's path (None without --record)."""
        self._reader.set_listener(None)  # no target after this one
        self.client.close()
        self._stop.set()
        self._wake.set()
        self._worker.join(timeout=5.0)
        self._drain()
        return self.recorder.close() if self.recorder is not None else None
