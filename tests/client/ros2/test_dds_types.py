"""The bridge's Cyclone DDS types serialize byte for byte as rosbags serializes ROS 2 messages."""

from __future__ import annotations

import numpy as np
from rosbags.typesys import Stores, get_typestore

from pdqik.client.ros2 import dds_types as d
from pdqik.client.ros2.dds import Discovery, discovery_from_environment, domain_config, qos_of
from pdqik.proto.ros2.messages import RosTime
from pdqik.proto.ros2.names import SENSOR_DATA

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types


def _header(sec, nanosec, frame):
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec), frame_id=frame
    )


def test_joint_state_is_rosbags_cdr():
    ours = d.JointState(d.Header(d.Time.of(RosTime(3, 9)), "b"), ["j1", "j22"], [0.5, -1.5]).serialize()
    msg = T["sensor_msgs/msg/JointState"](
        header=_header(3, 9, "b"),
        name=["j1", "j22"],
        position=np.array([0.5, -1.5]),
        velocity=np.array([], dtype=np.float64),
        effort=np.array([], dtype=np.float64),
    )
    assert ours == bytes(TS.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


def test_pose_stamped_and_tf_are_rosbags_cdr():
    pose = d.PoseStamped(
        d.Header(d.Time(1, 2), "base"), d.Pose(d.Point(1, 2, 3), d.Quaternion(0, 0, 0.6, 0.8))
    )
    msg = T["geometry_msgs/msg/PoseStamped"](
        header=_header(1, 2, "base"),
        pose=T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=1.0, y=2.0, z=3.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.6, w=0.8),
        ),
    )
    assert pose.serialize() == bytes(TS.serialize_cdr(msg, "geometry_msgs/msg/PoseStamped"))
    tf = d.TFMessage([d.TransformStamped(d.Header(d.Time(1, 2), "a"), "b", d.Transform(d.Vector3(1, 2, 3)))])
    theirs = T["tf2_msgs/msg/TFMessage"](
        transforms=[
            T["geometry_msgs/msg/TransformStamped"](
                header=_header(1, 2, "a"),
                child_frame_id="b",
                transform=T["geometry_msgs/msg/Transform"](
                    translation=T["geometry_msgs/msg/Vector3"](x=1.0, y=2.0, z=3.0),
                    rotation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
                ),
            )
        ]
    )
    assert tf.serialize() == bytes(TS.serialize_cdr(theirs, "tf2_msgs/msg/TFMessage"))


def test_diagnostic_array_is_rosbags_cdr():
    ours = d.DiagnosticArray(
        d.Header(d.Time(4, 5), ""), [d.DiagnosticStatus(1, "n", "m", "h", [d.KeyValue("k", "v")])]
    )
    msg = T["diagnostic_msgs/msg/DiagnosticArray"](
        header=_header(4, 5, ""),
        status=[
            T["diagnostic_msgs/msg/DiagnosticStatus"](
                level=1,
                name="n",
                message="m",
                hardware_id="h",
                values=[T["diagnostic_msgs/msg/KeyValue"](key="k", value="v")],
            )
        ],
    )
    assert ours.serialize() == bytes(TS.serialize_cdr(msg, "diagnostic_msgs/msg/DiagnosticArray"))


def test_discovery_follows_ros_2s_environment_but_defaults_to_localhost():
    assert discovery_from_environment({}) == Discovery.LOCALHOST
    assert discovery_from_environment({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}) == Discovery.SUBNET
    assert (
        discovery_from_environment({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_LOCALHOST_ONLY": "1"})
        == Discovery.LOCALHOST
    )
    assert discovery_from_environment({"ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF"}) == Discovery.OFF


def test_the_domain_configuration_is_rmw_cyclonedds_cpps():
    local = domain_config(Discovery.LOCALHOST)
    assert "<AllowMulticast>false</AllowMulticast>" in local and '<Peer address="localhost"/>' in local
    assert "<MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>" in local
    subnet = domain_config(Discovery.SUBNET, ("10.0.0.5",))
    assert "AllowMulticast" not in subnet and '<Peer address="10.0.0.5"/>' in subnet
    assert "<Tag>ros_discovery_off_7</Tag>" in domain_config(Discovery.OFF, pid=7)


def test_every_endpoint_carries_the_type_hash_in_its_user_data():
    from cyclonedds.qos import Policy

    qos = qos_of(SENSOR_DATA, "RIHS01_ab")
    assert qos[Policy.Userdata].data == b"typehash=RIHS01_ab;"
    assert isinstance(qos[Policy.Reliability], type(Policy.Reliability.BestEffort))
