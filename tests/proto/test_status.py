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


def test_the_zero_value_is_unspecified_so_an_unset_status_never_reads_ok():
    assert WireStatus.UNSPECIFIED == 0 == pdqik_pb2.STATUS_UNSPECIFIED
    assert WireStatus.OK == 12 == pdqik_pb2.STATUS_OK
    assert WireStatus(pdqik_pb2.Solution().status) is WireStatus.UNSPECIFIED
    assert WireStatus(pdqik_pb2.Solution.FromString(b"").status) is not WireStatus.OK


def test_every_v1_value_but_ok_keeps_its_number_so_a_v1_client_reads_unsupported_version():
    assert WireStatus.UNSUPPORTED_VERSION == 6  # v1's number: a v1 client reads its rejection right
    assert [s.name for s in WireStatus if s < WireStatus.OK][1:] == [
        "DEADLINE_MISSED", "NOT_CONVERGED", "UNREACHABLE", "AT_BOUND", "INVALID_TARGET",
        "UNSUPPORTED_VERSION", "UNKNOWN_ROBOT", "DECODE_ERROR", "STALE", "SUPERSEDED", "INTERNAL_ERROR",
    ]  # fmt: skip


def test_the_values_for_the_next_issues_are_reserved_after_ok():
    names = ["LIMITED", "SEARCHING", "BUSY", "TOO_LARGE", "EXPIRED"]
    assert [WireStatus[n].value for n in names] == [13, 14, 15, 16, 17]


def test_an_unknown_value_from_a_newer_peer_is_an_error_never_ok():
    from pdqik.proto.status import wire_status

    assert wire_status(999) is WireStatus.INTERNAL_ERROR
    assert wire_status(12) is WireStatus.OK


def test_proto_name_round_trips_through_the_generated_enum():
    for status in WireStatus:
        assert pdqik_pb2.Status.Value(status.proto_name) == status
        assert WireStatus(pdqik_pb2.Status.Value(status.proto_name)) is status


def test_wire_status_can_be_assigned_to_and_read_from_a_message_field():
    msg = pdqik_pb2.ErrorReply(status=WireStatus.STALE)
    assert WireStatus(msg.status) is WireStatus.STALE
