"""Server-to-client messages: Solution, ServerStatus, RobotInfo, ErrorReply."""

from __future__ import annotations

import time

import pytest

from pdqik.common.statistics import Percentiles
from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.codec import (
    decode_error_reply,
    decode_robot_info,
    decode_server_status,
    decode_solution,
    decode_target,
    encode_error_reply,
    encode_robot_info,
    encode_server_status,
    encode_solution,
    encode_target,
)
from pdqik.proto.errors import DecodeError, UnsupportedVersionError
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.proto.values import SectionInfoValues, SectionStateValues

ACHIEVED = Pose((1.0, 2.0, 3.0), (0.0, 1.0, 0.0, 0.0))


def _target():
    return decode_target(encode_target("arm1", 77, Pose((1.0, 2.0, 3.1)), -123, client_id="c1"))


def _solution(**overrides) -> bytes:
    fields = dict(
        server_receive_time_ns=1_000,
        status=WireStatus.AT_BOUND,
        solve_status=WireStatus.NOT_CONVERGED,
        sections=[SectionStateValues(0.5, -1.0, (0.25, -0.125, -0.125)), SectionStateValues(0.1, 2.0)],
        achieved_pose=ACHIEVED,
        position_error_mm=0.1,
        orientation_error_rad=0.02,
        iterations=7,
        solve_time_us=180.5,
        deadline_us=800.0,
        superseded_sequences=[75, 76],
        message="theta clamped",
        server_send_time_ns=2_000,
    )
    fields.update(overrides)
    return encode_solution(_target(), **fields)


def test_solution_echoes_the_target_and_carries_every_field():
    sol = decode_solution(_solution())
    assert (sol.robot_id, sol.sequence, sol.client_send_time_ns) == ("arm1", 77, -123)
    assert (sol.server_receive_time_ns, sol.server_send_time_ns) == (1_000, 2_000)
    assert (sol.status, sol.solve_status) == (WireStatus.AT_BOUND, WireStatus.NOT_CONVERGED)
    assert [(s.theta_rad, s.phi_rad, list(s.cable_displacement_mm)) for s in sol.sections] == [
        (0.5, -1.0, [0.25, -0.125, -0.125]),
        (0.1, 2.0, []),
    ]
    assert (sol.x_mm, sol.y_mm, sol.z_mm, sol.qw, sol.qx, sol.qy, sol.qz) == ACHIEVED.as_tuple()
    assert (sol.position_error_mm, sol.orientation_error_rad) == (0.1, 0.02)
    assert (sol.iterations, sol.solve_time_us, sol.deadline_us) == (7, 180.5, 800.0)
    assert list(sol.superseded_sequences) == [75, 76]
    assert sol.message == "theta clamped" and sol.protocol_version == 2
    assert sol.client_id == "c1"


def test_solution_send_time_defaults_to_the_monotonic_clock_at_encoding():
    before = time.monotonic_ns()
    sent = decode_solution(_solution(server_send_time_ns=None)).server_send_time_ns
    assert before <= sent <= time.monotonic_ns()


def test_server_status_carries_counters_and_percentile_blocks():
    latency = Percentiles(p50_us=210.0, p99_us=450.0, p999_us=700.0, max_us=900.0, count=5000)
    data = encode_server_status(
        robot_id="arm1",
        server_time_ns=5,
        uptime_s=12.5,
        state=WireStatus.STALE,
        received=10,
        answered=8,
        superseded=1,
        rejected=1,
        missed=2,
        receive_to_publish=latency,
        solve_time=latency,
        rate_hz=999.5,
        last_sequence=77,
        message="no target for 2 s",
    )
    status = decode_server_status(data)
    assert (status.robot_id, status.server_time_ns, status.uptime_s) == ("arm1", 5, 12.5)
    assert status.state == WireStatus.STALE
    counters = (status.received, status.answered, status.superseded, status.rejected, status.missed)
    assert counters == (10, 8, 1, 1, 2)
    rtp = status.receive_to_publish
    summary = (rtp.p50_us, rtp.p99_us, rtp.p999_us, rtp.max_us, rtp.count)
    assert summary == (210.0, 450.0, 700.0, 900.0, 5000)
    assert status.HasField("solve_time") and not status.HasField("tick_lateness")
    assert (status.rate_hz, status.last_sequence) == (999.5, 77)
    assert status.message == "no target for 2 s"


def test_robot_info_sums_the_section_lengths():
    sections = [
        SectionInfoValues(100.0, 1.5, 3, 4.0, 0.0),
        SectionInfoValues(80.5, 1.2, 3, 3.5, 0.5),
    ]
    data = encode_robot_info(robot_id="arm1", name="Two-section arm", sections=sections, key_prefix="pdq")
    info = decode_robot_info(data)
    assert (info.robot_id, info.name, info.key_prefix) == ("arm1", "Two-section arm", "pdq")
    assert info.total_length_mm == 180.5
    s = info.sections[1]
    geometry = (s.length_mm, s.max_bending_rad, s.cable_count, s.cable_radius_mm, s.cable_offset_rad)
    assert geometry == (80.5, 1.2, 3, 3.5, 0.5)


def test_error_reply_without_a_sequence_leaves_the_field_absent():
    reply = decode_error_reply(encode_error_reply("arm1", WireStatus.DECODE_ERROR, "bad bytes"))
    assert not reply.HasField("sequence")
    assert (reply.status, reply.message) == (WireStatus.DECODE_ERROR, "bad bytes")


def test_error_reply_keeps_a_zero_sequence_distinct_from_none():
    reply = decode_error_reply(encode_error_reply("arm1", WireStatus.STALE, "late", sequence=0))
    assert reply.HasField("sequence") and reply.sequence == 0


@pytest.mark.parametrize(
    ("decode", "cls"),
    [
        (decode_solution, pb.Solution),
        (decode_server_status, pb.ServerStatus),
        (decode_robot_info, pb.RobotInfo),
        (decode_error_reply, pb.ErrorReply),
    ],
)
def test_server_messages_of_another_version_are_rejected(decode, cls):
    data = cls(protocol_version=9, robot_id="arm1").SerializeToString()
    expected = rf"{cls.DESCRIPTOR.name} has protocol_version 9"
    with pytest.raises(UnsupportedVersionError, match=expected):
        decode(data)


@pytest.mark.parametrize(
    "decode", [decode_solution, decode_server_status, decode_robot_info, decode_error_reply]
)
def test_undecodable_server_messages_raise_decode_error(decode):
    with pytest.raises(DecodeError, match=r"is not a valid pdqik\.v2\."):
        decode(b"\x0a\xff\xff\xff")
