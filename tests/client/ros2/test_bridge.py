"""pdq-ros2 between a real server and a Cyclone DDS participant of the test's own (its own types,
its own domain configuration): PoseStamped in, JointState and the tip back, names, units and the
tip against the forward kinematics; the recording read back with rosbags.

No ``from __future__ import annotations``: cyclonedds reads the field types at run time.
"""

import json
import os
import random
import subprocess
import sys
import time
from dataclasses import dataclass, field

import numpy as np
import pytest
from cyclonedds.core import Listener
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import final
from cyclonedds.idl.types import float64, int32, sequence, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from pdqik.common.processes import stop_child
from pdqik.server.core.kinematics import tip_pose

from server_process import ServerProcess

pytestmark = pytest.mark.system

# -- the test's own ROS 2 types (what a ROS 2 node on rmw_cyclonedds_cpp puts on the wire) --------


@dataclass
@final
class Stamp(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
@final
class Hdr(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Stamp = field(default_factory=Stamp)
    frame_id: str = ""


@dataclass
@final
class Pt(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
@final
class Quat(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
@final
class PoseMsg(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Pt = field(default_factory=Pt)
    orientation: Quat = field(default_factory=Quat)


@dataclass
@final
class PoseStampedMsg(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    header: Hdr = field(default_factory=Hdr)
    pose: PoseMsg = field(default_factory=PoseMsg)


@dataclass
@final
class JointStateMsg(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Hdr = field(default_factory=Hdr)
    name: sequence[str] = field(default_factory=list)
    position: sequence[float64] = field(default_factory=list)
    velocity: sequence[float64] = field(default_factory=list)
    effort: sequence[float64] = field(default_factory=list)


LOCALHOST = (
    "<CycloneDDS><Domain><General><AllowMulticast>false</AllowMulticast></General><Discovery>"
    "<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>"
    '<Peers><Peer address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>'
)
SENSOR = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(5), Policy.Durability.Volatile)
TARGET_M = (0.0198, 0.0, 0.1485)  # the paper's circle start, m


class Collector:
    def __init__(self):
        self.samples = []

    def __call__(self, reader):
        now = time.time_ns()
        self.samples.extend((now, s) for s in reader.take(N=64))


@pytest.fixture
def domain_id():
    return random.Random(os.getpid() ^ time.time_ns()).randrange(100, 230)


def _bridge(tmp_path, server, domain_id, *extra):
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain_id), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    env.pop("CYCLONEDDS_URI", None)
    args = [
        sys.executable,
        "-m",
        "pdqik.client.ros2.cli",
        "--mode",
        "client",
        "--connect",
        server.endpoint,
        *extra,
    ]
    log = open(tmp_path / "bridge.log", "wb")  # noqa: SIM115 - closed by the caller's stop
    return subprocess.Popen(args, env=env, stdout=log, stderr=subprocess.STDOUT), log


def test_pose_stamped_in_joint_state_out_in_ros_units_and_the_session_recorded(
    tmp_path, paper_robot, domain_id
):
    bag = tmp_path / "session.mcap"
    with ServerProcess(tmp_path, ["paper3.toml"]) as server:
        bridge, log = _bridge(
            tmp_path,
            server,
            domain_id,
            "--record",
            str(bag),
            "--json",
            str(tmp_path / "b.json"),
            "--tf-every",
            "5",
        )
        try:
            domain = Domain(domain_id, LOCALHOST)  # kept: a collected Domain falls back to the defaults
            dp = DomainParticipant(domain_id)
            target = DataWriter(dp, Topic(dp, "rt/pdq/paper3/target", PoseStampedMsg), qos=SENSOR)
            joints, tips = Collector(), Collector()
            readers = [
                DataReader(
                    dp,
                    Topic(dp, "rt/pdq/paper3/joint_states", JointStateMsg),
                    qos=SENSOR,
                    listener=Listener(on_data_available=joints),
                ),
                DataReader(
                    dp,
                    Topic(dp, "rt/pdq/paper3/tip_pose", PoseStampedMsg),
                    qos=SENSOR,
                    listener=Listener(on_data_available=tips),
                ),
            ]
            sent = {}
            deadline = time.monotonic() + 30.0
            k = 0
            while time.monotonic() < deadline and k < 6000 and (len(joints.samples) < 300 or k < 600):
                k += 1
                stamp = Stamp(1_800_000_000, k)
                sent[(stamp.sec, stamp.nanosec)] = time.time_ns()
                pose = PoseMsg(Pt(*TARGET_M), Quat(0.0, 0.0, 0.0, 1.0))
                target.write(PoseStampedMsg(Hdr(stamp, "paper3_base"), pose))
                time.sleep(0.005)
            # a target in another frame is refused by the bridge, not sent to the robot
            target.write(PoseStampedMsg(Hdr(Stamp(1, 1), "world"), PoseMsg(Pt(0.0, 0.0, 0.1))))
            time.sleep(0.3)
            assert bridge.poll() is None, (tmp_path / "bridge.log").read_text()
            del readers, domain
        finally:
            code = stop_child(bridge, 10.0)
            log.close()
        assert code == 0, (tmp_path / "bridge.log").read_text()
    assert len(joints.samples) >= 300 and len(tips.samples) >= 300
    _, js = joints.samples[-1]
    assert list(js.name) == [f"paper3_section{i}_{a}" for i in (1, 2, 3) for a in ("theta", "phi")]
    assert js.header.frame_id == "paper3_base"
    assert all((s.header.stamp.sec, s.header.stamp.nanosec) in sent for _, s in joints.samples)  # echoed
    by_stamp = {(s.header.stamp.sec, s.header.stamp.nanosec): s for _, s in tips.samples}
    checked = 0
    for _, s in joints.samples[-50:]:
        key = (s.header.stamp.sec, s.header.stamp.nanosec)
        if key in by_stamp:
            pos_mm, quat = tip_pose(paper_robot, list(s.position))
            tip = by_stamp[key].pose
            np.testing.assert_allclose(
                [tip.position.x, tip.position.y, tip.position.z], pos_mm / 1000, atol=1e-9
            )
            np.testing.assert_allclose(
                [tip.orientation.w, tip.orientation.x, tip.orientation.y, tip.orientation.z], quat, atol=1e-9
            )
            checked += 1
    assert checked >= 10
    final_tip = tips.samples[-1][1].pose.position
    assert (
        np.linalg.norm(np.subtract([final_tip.x, final_tip.y, final_tip.z], TARGET_M)) < 1e-4
    )  # reached, in m
    stats = json.loads((tmp_path / "b.json").read_text())
    assert stats["refused"] == 1 and "world" in stats["last_refusal"] and stats["answered"] >= 300
    _check_bag(bag, stats)


def _check_bag(bag, stats):
    ts = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader:
        topics = {c.topic: c for c in reader.connections}
        assert set(topics) == {
            "/pdq/paper3/target",
            "/pdq/paper3/joint_states",
            "/pdq/paper3/cable_states",
            "/pdq/paper3/tip_pose",
            "/diagnostics",
            "/tf",
        }
        assert topics["/pdq/paper3/joint_states"].msgtype == "sensor_msgs/msg/JointState"
        counts = {t: 0 for t in topics}
        last = {}
        for conn, _, raw in reader.messages():
            counts[conn.topic] += 1
            last[conn.topic] = ts.deserialize_cdr(raw, conn.msgtype)
    assert counts["/pdq/paper3/joint_states"] == counts["/pdq/paper3/tip_pose"] == stats["answered"]
    assert counts["/pdq/paper3/target"] == stats["received"] and counts["/diagnostics"] >= 1
    assert counts["/tf"] == stats["tf"] >= stats["answered"] // 5
    assert last["/pdq/paper3/cable_states"].name[0] == "paper3_section1_cable0"
    assert [t.child_frame_id for t in last["/tf"].transforms] == [
        "paper3_section1",
        "paper3_section2",
        "paper3_section3",
    ]
    assert last["/diagnostics"].status[0].hardware_id == "paper3"
