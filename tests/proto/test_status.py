"""WireStatus mirrors the proto Status enum value for value."""

from __future__ import annotations

from pdqik.proto import pdqik_pb2
from pdqik.proto.status import PROTO_PREFIX, WireStatus


def test_wire_status_has_exactly_the_proto_enum_names_and_values():
    proto = {name.removeprefix(PROTO_PREFIX): value for name, value in pdqik_pb2.Status.items()}
    assert {s.name: s.value for s in WireStatus} == proto


def test_every_proto_enum_name_carries_the_status_prefix():
    # items(), not iteration: the generated enum wrapper is not iterable
    assert all(name.startswith(PROTO_PREFIX) for name, _ in pdqik_pb2.Status.items())


def test_ok_is_zero_so_an_unset_status_field_reads_ok():
    assert WireStatus.OK == 0 == pdqik_pb2.STATUS_OK


def test_proto_name_round_trips_through_the_generated_enum():
    for status in WireStatus:
        assert pdqik_pb2.Status.Value(status.proto_name) == status
        assert WireStatus(pdqik_pb2.Status.Value(status.proto_name)) is status


def test_wire_status_can_be_assigned_to_and_read_from_a_message_field():
    msg = pdqik_pb2.ErrorReply(status=WireStatus.STALE)
    assert WireStatus(msg.status) is WireStatus.STALE
