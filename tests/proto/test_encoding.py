"""Every message's Zenoh encoding: application/protobuf with the message's full name."""

from __future__ import annotations

import zenoh

from pdqik.proto import encoding
from pdqik.proto import pdqik_pb2 as pb


def test_each_message_has_its_own_schema_under_the_v2_package():
    assert str(encoding.SOLUTION) == "application/protobuf;pdqik.v2.Solution"
    assert str(encoding.encoding_of(pb.Target)) == "application/protobuf;pdqik.v2.Target"
    names = {str(e) for e in (encoding.TARGET, encoding.SOLUTION, encoding.ERROR_REPLY, encoding.ROBOT_INFO)}
    assert len(names) == 4


def test_a_sample_of_another_schema_or_none_does_not_match():
    assert encoding.matches(encoding.encoding_of(pb.Solution), encoding.SOLUTION)
    assert not encoding.matches(encoding.ERROR_REPLY, encoding.SOLUTION)
    assert not encoding.matches(zenoh.Encoding.ZENOH_BYTES, encoding.SOLUTION)  # a v1 server's put
    assert not encoding.matches(zenoh.Encoding.APPLICATION_PROTOBUF, encoding.SOLUTION)
