"""ROS 2 names, types and hashes of the face, against rosbags and rmw_zenoh's documented examples."""

from __future__ import annotations

import pytest
from rosbags.typesys import Stores, get_typestore

from pdqik.proto.ros2 import names
from pdqik.proto.ros2.names import RosNameError, RosNaming, RosType


@pytest.mark.parametrize("store", [Stores.ROS2_JAZZY, Stores.ROS2_KILTED, Stores.LATEST])
@pytest.mark.parametrize(
    "ros_type", [names.POSE_STAMPED, names.JOINT_STATE, names.TF_MESSAGE, names.DIAGNOSTIC_ARRAY]
)
def test_the_type_hashes_are_rosbags_rihs01_of_jazzy_kilted_and_the_latest(store, ros_type):
    assert get_typestore(store).hash_rihs01(ros_type.name) == ros_type.type_hash


def test_rosbags_hashes_agree_with_rmw_zenohs_documented_string_example():
    # rmw_zenoh docs/design.md: 0/chatter/std_msgs::msg::dds_::String_/RIHS01_df668c74...
    expected = "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
    assert get_typestore(Stores.ROS2_JAZZY).hash_rihs01("std_msgs/msg/String") == expected
    assert RosType("std_msgs/msg/String", expected).dds_name == "std_msgs::msg::dds_::String_"


def test_dds_names_follow_rmw_cyclonedds():
    naming = RosNaming.default("paper3")
    assert naming.joint_states.dds_name == "rt/pdq/paper3/joint_states"
    assert names.JOINT_STATE.dds_name == "sensor_msgs::msg::dds_::JointState_"
    assert naming.tf.dds_name == "rt/tf"


def test_joint_cable_and_frame_names_of_a_three_section_robot():
    naming = RosNaming.default("paper3")
    assert naming.joint_names(2) == (
        "paper3_section1_theta",
        "paper3_section1_phi",
        "paper3_section2_theta",
        "paper3_section2_phi",
    )
    assert naming.cable_names((2, 1)) == (
        "paper3_section1_cable0",
        "paper3_section1_cable1",
        "paper3_section2_cable0",
    )
    assert naming.tf_frames(3) == (
        ("paper3_base", "paper3_section1"),
        ("paper3_section1", "paper3_section2"),
        ("paper3_section2", "paper3_section3"),
    )


def test_a_robot_id_with_a_dash_gives_valid_ros_names():
    naming = RosNaming.default("my-robot")
    assert naming.namespace == "/pdq/my_robot" and naming.base_frame == "my_robot_base"
    assert RosNaming.default("3arm").namespace == "/pdq/_3arm"


@pytest.mark.parametrize("namespace", ["pdq", "/pdq/", "/pdq//x", "/1pdq", "/pd-q", ""])
def test_a_namespace_that_is_not_a_ros_name_is_refused_with_its_value(namespace):
    with pytest.raises(RosNameError, match="is not a fully qualified ROS 2 name"):
        RosNaming.default("paper3", namespace=namespace)


def test_a_frame_prefix_with_a_slash_is_refused():
    with pytest.raises(RosNameError, match="frame prefix"):
        RosNaming.default("paper3", frame_prefix="a/b")


def test_the_stream_is_sensor_data_and_the_status_reliable():
    naming = RosNaming.default("paper3")
    assert not naming.joint_states.qos.reliable and naming.joint_states.qos.depth == 5
    assert naming.diagnostics.qos.reliable and naming.tf.qos.reliable and naming.tf.qos.depth == 100
