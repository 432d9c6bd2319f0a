"""The rmw_zenoh face in the server loop, seen from plain Zenoh sessions that speak rmw_zenoh's format
with rosbags' CDR (not ours): PoseStamped in, JointState, cables, tip, /tf and /diagnostics out."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest
import zenoh
from rosbags.typesys import Stores, get_typestore

from pdqik.proto.codec import decode_solution, encode_target
from pdqik.proto.pose import Pose
from pdqik.proto.ros2.rmw_zenoh import Attachment, topic_key
from pdqik.server.core.kinematics import tip_pose
from pdqik.server.core.tendons import cable_displacements_mm
from pdqik.server.runtime.gc_monitor import GcMonitor
from pdqik.server.runtime.loop import ServerLoop
from pdqik.server.runtime.options import ServerOptions
from pdqik.server.runtime.ros2_face import Ros2Face
from pdqik.server.runtime.ros2_options import Ros2FaceOptions
from pdqik.server.runtime.service import RobotService

from loopback import connecting_session, drain, free_port, listening_session, wait_for

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types
DOMAIN = 17
START = (19.8, 0.0, 148.5)  # mm, the paper's circle start


class Rig:
    def __init__(self, robot, **face):
        port = free_port()
        self.server, self.client = listening_session(port), connecting_session(port)
        self.options = ServerOptions(warmup_solves=5, log_every_s=0.0, deadline_us=2e6, status_hz=20.0)
        gc = GcMonitor()
        self.service = RobotService(self.server, robot, self.options, gc)
        self.service.warm_up()
        self.face = Ros2Face(
            self.server, self.service, Ros2FaceOptions(enabled=True, domain_id=DOMAIN, **face)
        )
        self.face.attach()
        self.loop = ServerLoop([self.face], self.options, gc)
        naming = self.face.naming
        sub = self.client.declare_subscriber
        fifo = zenoh.handlers.FifoChannel
        self.subs = {
            t.name: sub(topic_key(DOMAIN, t, any_hash=True), fifo(4096)) for t in naming.topics()[1:]
        }
        self.target = self.client.declare_publisher(topic_key(DOMAIN, naming.target))
        self.pdq_target = self.client.declare_publisher(self.service.keys.target)
        self.solutions = self.client.declare_subscriber(self.service.keys.solution, fifo(4096))
        assert wait_for(lambda: self.target.matching_status.matching, 5.0)
        assert wait_for(self.face.matched, 5.0)
        self._seq = 0

    def send_pose(
        self, pos_mm, frame="paper3_base", stamp=(1_700_000_000, 5), quat_xyzw=(0.0, 0.0, 0.0, 1.0)
    ):
        self._seq += 1
        msg = T["geometry_msgs/msg/PoseStamped"](
            header=T["std_msgs/msg/Header"](
                stamp=T["builtin_interfaces/msg/Time"](sec=stamp[0], nanosec=stamp[1]), frame_id=frame
            ),
            pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](
                    x=pos_mm[0] / 1000, y=pos_mm[1] / 1000, z=pos_mm[2] / 1000
                ),
                orientation=T["geometry_msgs/msg/Quaternion"](
                    x=quat_xyzw[0], y=quat_xyzw[1], z=quat_xyzw[2], w=quat_xyzw[3]
                ),
            ),
        )
        attachment = Attachment(self._seq, time.time_ns(), b"\x07" * 16).encode()
        self.target.put(bytes(TS.serialize_cdr(msg, "geometry_msgs/msg/PoseStamped")), attachment=attachment)

    def run(self, sender, seconds):
        thread = threading.Thread(target=sender, daemon=True)
        thread.start()
        self.loop.run(max_ticks=round(1000 * seconds))
        thread.join(timeout=5.0)

    def received(self, topic, typename):
        return [
            (TS.deserialize_cdr(s.payload.to_bytes(), typename), Attachment.decode(s.attachment.to_bytes()))
            for s in drain(self.subs[topic.name], 1.0)
        ]

    def close(self):
        self.client.close()
        self.server.close()


@pytest.fixture
def rig(paper_robot):
    r = Rig(paper_robot)
    yield r
    r.close()


def test_a_pose_stamped_over_rmw_zenoh_is_answered_on_every_topic_in_ros_units(paper_robot, rig):
    def sender():
        for k in range(40):
            rig.send_pose((START[0], 0.05 * k, START[2]), stamp=(1_700_000_000, 1000 + k))
            time.sleep(0.01)

    rig.run(sender, 0.7)
    naming = rig.face.naming
    joints = rig.received(naming.joint_states, "sensor_msgs/msg/JointState")
    cables = rig.received(naming.cable_states, "sensor_msgs/msg/JointState")
    tips = rig.received(naming.tip_pose, "geometry_msgs/msg/PoseStamped")
    assert len(joints) == len(cables) == len(tips) == rig.face.counts["answers_published"] >= 30
    js, att = joints[-1]
    assert js.name == [
        "paper3_section1_theta",
        "paper3_section1_phi",
        "paper3_section2_theta",
        "paper3_section2_phi",
        "paper3_section3_theta",
        "paper3_section3_phi",
    ]
    assert js.header.frame_id == "paper3_base" and len(js.velocity) == len(js.effort) == 0
    # the stamp of the answered PoseStamped is echoed; the rmw_zenoh attachment counts from 1
    assert (js.header.stamp.sec, js.header.stamp.nanosec) == (1_700_000_000, 1039)
    assert [a.sequence for _, a in joints] == list(range(1, len(joints) + 1)) and len(att.gid) == 16
    config = [float(v) for v in js.position]
    pos_mm, quat_wxyz = tip_pose(paper_robot, config)
    tip = tips[-1][0].pose
    np.testing.assert_allclose([tip.position.x, tip.position.y, tip.position.z], pos_mm / 1000, atol=1e-9)
    np.testing.assert_allclose(
        [tip.orientation.w, tip.orientation.x, tip.orientation.y, tip.orientation.z], quat_wxyz, atol=1e-9
    )
    # the same answer on our wire, in mm: the ROS face says it in metres
    solution = decode_solution(drain(rig.solutions, 1.0)[-1].payload.to_bytes())
    assert solution.client_id == "ros2-zenoh" and solution.sequence == 40
    assert (tip.position.x, tip.position.y, tip.position.z) == pytest.approx(
        (solution.x_mm / 1000, solution.y_mm / 1000, solution.z_mm / 1000), abs=1e-12
    )
    assert config == pytest.approx(
        [v for s in solution.sections for v in (s.theta_rad, s.phi_rad)], abs=1e-15
    )
    cs = cables[-1][0]
    assert cs.name[0] == "paper3_section1_cable0" and len(cs.name) == 9
    expected = [v / 1000 for row in cable_displacements_mm(paper_robot, config) for v in row]
    np.testing.assert_allclose(cs.position, expected, atol=1e-12)


def test_tf_is_decimated_and_chains_the_section_frames_to_the_tip(paper_robot):
    rig = Rig(paper_robot, tf_every=5)
    try:

        def sender():
            for _ in range(20):
                rig.send_pose(START)
                time.sleep(0.01)

        rig.run(sender, 0.4)
        tfs = rig.received(rig.face.naming.tf, "tf2_msgs/msg/TFMessage")
        answers = rig.face.counts["answers_published"]
        assert len(tfs) == math.ceil(answers / 5) and answers >= 15
        frames = tfs[-1][0].transforms
        assert [(f.header.frame_id, f.child_frame_id) for f in frames] == [
            ("paper3_base", "paper3_section1"),
            ("paper3_section1", "paper3_section2"),
            ("paper3_section2", "paper3_section3"),
        ]
        tip_z = sum(f.transform.translation.z for f in frames)  # roughly straight up: chained z adds
        assert 0.14 < tip_z < 0.166
    finally:
        rig.close()


def test_answers_to_other_clients_are_published_with_the_wall_clock_stamp(rig):
    def sender():
        for seq in range(1, 11):
            rig.pdq_target.put(encode_target("paper3", seq, Pose(START), time.monotonic_ns(), "haptic"))
            time.sleep(0.01)

    before = time.time_ns()
    rig.run(sender, 0.3)
    joints = rig.received(rig.face.naming.joint_states, "sensor_msgs/msg/JointState")
    assert len(joints) >= 8
    stamp = joints[-1][0].header.stamp
    assert before <= stamp.sec * 10**9 + stamp.nanosec <= time.time_ns()


def test_a_target_in_another_frame_or_malformed_is_refused_named_and_nothing_moves(rig):
    def sender():
        rig.send_pose(START, frame="world")
        rig.target.put(b"\x00\x01\x00\x00\x01")
        rig.target.put(bytes(5000))
        time.sleep(0.1)

    rig.run(sender, 0.3)
    assert rig.face.counts["refused"] == 3 and rig.face.counts["forwarded"] == 0
    assert rig.service.responder.counters().received == 0
    assert "at most 1024" in rig.face.face_stats()["last_refusal"]
    diags = rig.received(rig.face.naming.diagnostics, "diagnostic_msgs/msg/DiagnosticArray")
    assert diags, "the status goes out at the status rate even with no answer"
    status = diags[-1][0].status[0]
    values = {kv.key: kv.value for kv in status.values}
    assert status.level == 3 and status.hardware_id == "paper3"  # STALE: no valid target
    assert values["ros2_targets_refused"] == "3" and values["state"] == "STALE"


def test_diagnostics_report_ok_and_the_face_cost_while_ros_targets_flow(rig):
    def sender():
        for _ in range(30):
            rig.send_pose(START)
            time.sleep(0.01)

    rig.run(sender, 0.5)
    diags = rig.received(rig.face.naming.diagnostics, "diagnostic_msgs/msg/DiagnosticArray")
    reports = [{kv.key: kv.value for kv in d[0].status[0].values} for d in diags]
    fresh = [r for r in reports if r["state"] == "OK"]  # while the targets flowed (then STALE)
    assert fresh and int(fresh[-1]["answered"]) >= 1
    assert float(fresh[-1]["ros2_publish_cost_p50_us"]) > 0.0
    assert rig.face.stats()["ros2_zenoh"]["publish_cost_us"]["count"] == rig.face.counts["answers_published"]
