"""rmw_zenoh's key expressions and attachment, against its design document and zenoh-ext's serializer."""

from __future__ import annotations

import pytest
import zenoh
from zenoh.ext import Int64, UInt8, z_serialize

from pdqik.proto.errors import DecodeError
from pdqik.proto.ros2 import names, rmw_zenoh
from pdqik.proto.ros2.names import RosNaming, RosType


def test_the_key_is_domain_name_type_and_hash_as_in_rmw_zenohs_examples():
    string = RosType(
        "std_msgs/msg/String", "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
    )
    assert rmw_zenoh.type_key(0, "/robot1/chatter", string) == (
        "0/robot1/chatter/std_msgs::msg::dds_::String_/"
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
    )


def test_the_target_subscription_takes_any_type_hash_of_its_type():
    key = rmw_zenoh.topic_key(7, RosNaming.default("paper3").target, any_hash=True)
    assert key == "7/pdq/paper3/target/geometry_msgs::msg::dds_::PoseStamped_/*"
    assert zenoh.KeyExpr(key).intersects(
        zenoh.KeyExpr(rmw_zenoh.topic_key(7, RosNaming.default("paper3").target))
    )
    humble = "7/pdq/paper3/target/geometry_msgs::msg::dds_::PoseStamped_/TypeHashNotSupported"
    assert zenoh.KeyExpr(key).intersects(zenoh.KeyExpr(humble))


def test_the_attachment_is_zenoh_exts_serialization_of_sequence_stamp_and_gid():
    gid = bytes(range(16))
    ours = rmw_zenoh.Attachment(42, 1_700_000_000_123_456_789, gid).encode()
    theirs = z_serialize((Int64(42), Int64(1_700_000_000_123_456_789), [UInt8(b) for b in gid])).to_bytes()
    assert ours == theirs and len(ours) == rmw_zenoh.ATTACHMENT_BYTES == 33


def test_an_attachment_decodes_to_what_was_encoded_and_the_counter_counts_from_one():
    counter = rmw_zenoh.AttachmentCounter(b"\x01" * 16)
    first, second = counter.next(10), counter.next(20)
    assert rmw_zenoh.Attachment.decode(first) == rmw_zenoh.Attachment(1, 10, b"\x01" * 16)
    assert rmw_zenoh.Attachment.decode(second).sequence == 2


@pytest.mark.parametrize("data", [b"", bytes(32), bytes(16) + b"\x18" + bytes(16)])
def test_an_attachment_of_another_layout_is_a_named_error(data):
    with pytest.raises(DecodeError, match="expected 33 bytes"):
        rmw_zenoh.Attachment.decode(data)


def test_every_topic_of_the_face_has_a_key_of_its_type():
    for topic in RosNaming.default("paper3").topics():
        assert topic.type.dds_name in rmw_zenoh.topic_key(0, topic)
    assert names.TF_MESSAGE.dds_name == "tf2_msgs::msg::dds_::TFMessage_"
