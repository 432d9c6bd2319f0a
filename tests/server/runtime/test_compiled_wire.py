"""The compiled codec: Solutions equal to the protobuf reference, Targets accepted only when the
Python decoder accepts them, with the same values."""

from __future__ import annotations

import math
import random
import struct

import pytest

from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.codec import decode_solution, decode_target, encode_target
from pdqik.proto.errors import ProtocolError
from pdqik.proto.messages import encode_solution
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.proto.values import SectionStateValues
from pdqik.server.core.robot import load_robot
from pdqik.server.core.solver import IkSolver
from pdqik.server.core.tendons import cable_displacements_mm
from pdqik.server.runtime.compiled_wire import WireCodec


@pytest.fixture(scope="module")
def codec(paper_robot):
    return WireCodec(paper_robot)


@pytest.fixture(scope="module")
def solved(paper_robot):
    solver = IkSolver(paper_robot)
    target = decode_target(encode_target("paper3", 42, Pose((19.8, 0.0, 148.5)), 777, client_id="c1"))
    result = solver.solve(target.pose)
    return target, result, solver.raw_output()


_ID_CHARS = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-"


def _client_id(rng: random.Random) -> str:
    """A random valid client id, 1..64 characters."""
    return "".join(rng.choice(_ID_CHARS) for _ in range(rng.randint(1, 64)))


def _encode(codec, target, output, **kw):
    args = dict(
        receive_ns=100,
        send_ns=250,
        status=WireStatus.OK,
        solve_status=WireStatus.OK,
        solve_time_us=4.5,
        deadline_us=1000.0,
        target_age_us=12.5,
        max_age_ms=100.0,
    )
    args.update(kw)
    superseded, message = args.pop("superseded", ()), args.pop("message", "")
    names = (
        "receive_ns",
        "send_ns",
        "status",
        "solve_status",
        "solve_time_us",
        "deadline_us",
        "target_age_us",
        "max_age_ms",
    )
    header = tuple(args[k] for k in names)
    return decode_solution(codec.encode_solution(output, target, header, superseded, message))


def test_solution_carries_the_echoes_times_configuration_cables_and_errors(paper_robot, codec, solved):
    target, result, output = solved
    sol = _encode(codec, target, output)
    assert (sol.robot_id, sol.sequence, sol.client_send_time_ns) == ("paper3", 42, 777)
    assert (sol.server_receive_time_ns, sol.server_send_time_ns) == (100, 250)
    assert (sol.status, sol.solve_status) == (WireStatus.OK, WireStatus.OK)
    assert [s.theta_rad for s in sol.sections] == list(result.theta_rad)
    assert [s.phi_rad for s in sol.sections] == list(result.phi_rad)
    cables = cable_displacements_mm(paper_robot, result.configuration())
    for section, want in zip(sol.sections, cables, strict=True):
        assert list(section.cable_displacement_mm) == pytest.approx(want, abs=1e-12)
    assert (sol.x_mm, sol.y_mm, sol.z_mm) == result.tip_position_mm
    assert (sol.qw, sol.qx, sol.qy, sol.qz) == result.tip_orientation_wxyz
    assert sol.position_error_mm == result.position_error_mm
    assert sol.orientation_error_rad == result.orientation_error_rad
    assert sol.iterations == result.iterations
    assert (sol.solve_time_us, sol.deadline_us) == (4.5, 1000.0)
    assert (sol.client_id, sol.target_age_us, sol.max_age_ms) == ("c1", 12.5, 100.0)


def test_solution_carries_the_margins_of_the_configuration_sent(paper_robot, codec, solved):
    target, result, output = solved
    sol = _encode(codec, target, output)
    limits = paper_robot.max_bending_rad()
    want = min(limit - abs(t) for limit, t in zip(limits, result.theta_rad, strict=True))
    assert sol.bending_margin_rad == pytest.approx(want, abs=1e-15)
    assert sol.reach_margin_mm == pytest.approx(
        paper_robot.total_length_mm - math.hypot(*result.tip_position_mm), abs=1e-12
    )


def test_solution_equals_the_protobuf_reference_encoder(paper_robot, codec, solved):
    target, result, output = solved
    cables = cable_displacements_mm(paper_robot, result.configuration())
    sections = [
        SectionStateValues(t, p, tuple(c))
        for t, p, c in zip(result.theta_rad, result.phi_rad, cables, strict=True)
    ]
    reference = encode_solution(
        target,
        server_receive_time_ns=-3,
        status=WireStatus.DEADLINE_MISSED,
        solve_status=WireStatus.AT_BOUND,
        sections=sections,
        achieved_pose=Pose(result.tip_position_mm, result.tip_orientation_wxyz),
        position_error_mm=result.position_error_mm,
        orientation_error_rad=result.orientation_error_rad,
        iterations=result.iterations,
        solve_time_us=7.25,
        deadline_us=500.0,
        superseded_sequences=[2**64 - 1, 0, 300],
        message="late by 3 µs",
        server_send_time_ns=2**62,
        target_age_us=321.5,
        max_age_ms=250.0,
        bending_margin_rad=min(
            lim - abs(t) for lim, t in zip(paper_robot.max_bending_rad(), result.theta_rad, strict=True)
        ),
        reach_margin_mm=paper_robot.total_length_mm - math.hypot(*result.tip_position_mm),
    )
    ours = codec.encode_solution(
        output,
        target,
        (-3, 2**62, WireStatus.DEADLINE_MISSED, WireStatus.AT_BOUND, 7.25, 500.0, 321.5, 250.0),
        [2**64 - 1, 0, 300],
        "late by 3 µs",
    )
    want, got = pb.Solution.FromString(reference), pb.Solution.FromString(ours)
    assert got.reach_margin_mm == pytest.approx(want.reach_margin_mm, abs=1e-12)  # sqrt vs hypot
    got.reach_margin_mm = want.reach_margin_mm
    for a, b in zip(want.sections, got.sections, strict=True):  # cables: same formula, other order
        assert list(b.cable_displacement_mm) == pytest.approx(list(a.cable_displacement_mm), abs=1e-12)
        del a.cable_displacement_mm[:], b.cable_displacement_mm[:]
    assert got == want


def test_long_superseded_lists_and_messages_grow_the_buffer_and_do_not_leak(codec, solved):
    target, _, output = solved
    many = list(range(10_000, 15_000))
    first = _encode(
        codec, target, output, superseded=many, message="x" * 5000, status=WireStatus.DEADLINE_MISSED
    )
    assert list(first.superseded_sequences) == many and first.message == "x" * 5000
    second = _encode(codec, target, output)
    assert list(second.superseded_sequences) == [] and second.message == ""
    assert second.status == WireStatus.OK


def test_robots_without_cables_and_with_many_sections_encode(robots_dir):
    robot = load_robot(robots_dir / "uniform12.toml")
    solver = IkSolver(robot)
    target = decode_target(
        encode_target(robot.robot_id, 1, Pose((10.0, 5.0, 0.9 * robot.total_length_mm)), 0, client_id="c1")
    )
    result = solver.solve(target.pose)
    sol = _encode(WireCodec(robot), target, solver.raw_output())
    assert [s.theta_rad for s in sol.sections] == list(result.theta_rad)
    assert [len(s.cable_displacement_mm) for s in sol.sections] == [s.tendons.count for s in robot.sections]


def _random_target(rng: random.Random, robot_id: str = "paper3") -> bytes:
    q = [rng.gauss(0.0, 1.0) for _ in range(4)]
    n = math.sqrt(sum(v * v for v in q)) * (1.0 + rng.uniform(-9e-4, 9e-4))
    pose = Pose(tuple(rng.uniform(-200.0, 200.0) for _ in range(3)), tuple(v / n for v in q))
    return encode_target(
        robot_id,
        rng.getrandbits(64),
        pose,
        rng.randint(-(2**63), 2**63 - 1),
        client_id=_client_id(rng),
        max_age_ms=rng.choice((0.0, rng.uniform(0.0, 10_000.0))),
    )


def test_valid_targets_decode_to_the_same_values_as_the_python_decoder(codec):
    rng = random.Random(7)
    for _ in range(2000):
        data = _random_target(rng)
        assert codec.decode_target(data) == decode_target(data, expected_robot_id="paper3")


def test_unknown_fields_are_skipped_and_repeated_fields_keep_the_last_value(codec):
    data = _random_target(random.Random(1))
    # field 40 varint, field 41 fixed32, field 42 bytes, then x_mm again (last one wins)
    extra = bytes([0xC0, 0x02, 0x96, 0x01, 0xCD, 0x02, 1, 2, 3, 4, 0xD2, 0x02, 2, 9, 9])
    extra += bytes([0x29]) + struct.pack("<d", -12.5)
    got = codec.decode_target(data + extra)
    assert got == decode_target(data + extra, expected_robot_id="paper3")
    assert got.pose.position_mm[0] == -12.5


@pytest.mark.parametrize("max_age_ms", [-1.0, 10_000.5, math.nan, math.inf])
def test_a_max_age_out_of_range_is_left_to_the_python_decoder(codec, max_age_ms):
    good = encode_target("paper3", 5, Pose((1.0, 2.0, 150.0)), 9, client_id="c1")
    data = good + bytes([0x69]) + struct.pack("<d", max_age_ms)  # field 13, 64-bit
    assert codec.decode_target(data) is None
    with pytest.raises(ProtocolError, match="max_age_ms"):
        decode_target(data, expected_robot_id="paper3")


def test_a_max_age_is_read_by_both_decoders(codec):
    data = encode_target("paper3", 5, Pose((1.0, 2.0, 150.0)), 9, client_id="c1", max_age_ms=250.0)
    got = codec.decode_target(data)
    assert got is not None and got.max_age_ms == 250.0
    assert got == decode_target(data, expected_robot_id="paper3")


def _varint(v: int) -> bytes:
    out = bytearray()
    while v >= 0x80:
        out.append(v & 0x7F | 0x80)
        v >>= 7
    return bytes(out + bytes([v]))


@pytest.mark.parametrize("field", [536870911, 536870912, 2**32 - 1, 2**40])
def test_extreme_field_numbers_are_accepted_only_where_protobuf_accepts_them(codec, field):
    data = _random_target(random.Random(field)) + _varint(field << 3) + bytes([1])
    try:
        want = decode_target(data, expected_robot_id="paper3")
    except ProtocolError:
        want = None
    got = codec.decode_target(data)
    assert got is None or got == want


@pytest.mark.parametrize(
    "why, hex_bytes",
    [
        ("6-byte tag", "88808080800001120670617065723341000000000000f03f"),
        ("bad UTF-8 in an earlier robot_id", "08011201ff120670617065723341000000000000f03f"),
        ("overlong UTF-8 in an earlier robot_id", "08011202c080120670617065723341000000000000f03f"),
    ],
)
def test_payloads_protobuf_rejects_are_never_accepted(codec, why, hex_bytes):
    data = bytes.fromhex(hex_bytes)
    with pytest.raises(ProtocolError):
        decode_target(data, expected_robot_id="paper3")
    assert codec.decode_target(data) is None, why


def test_a_five_byte_tag_is_accepted_like_protobuf_does(codec):
    data = bytes.fromhex("888080800002120670617065723341000000000000f03f62026331")
    assert codec.decode_target(data) == decode_target(data, expected_robot_id="paper3")


@pytest.mark.parametrize(
    "why, pose, kw",
    [
        ("NaN", Pose((math.nan, 0.0, 100.0)), {}),
        ("infinity", Pose((0.0, math.inf, 100.0)), {}),
        ("norm off", Pose((0.0, 0.0, 100.0), (1.01, 0.0, 0.0, 0.0)), {}),
        ("other robot", Pose((0.0, 0.0, 100.0)), {"robot_id": "other"}),
        ("old version", Pose((0.0, 0.0, 100.0)), {"version": 7}),
    ],
)
def test_invalid_targets_are_left_to_the_python_decoder(codec, why, pose, kw):
    msg = pb.Target(
        protocol_version=kw.get("version", 2),
        robot_id=kw.get("robot_id", "paper3"),
        sequence=5,
        client_id=kw.get("client_id", "c1"),
        x_mm=pose.position_mm[0],
        y_mm=pose.position_mm[1],
        z_mm=pose.position_mm[2],
        qw=pose.orientation_wxyz[0],
    )
    data = msg.SerializeToString()
    assert codec.decode_target(data) is None, why
    with pytest.raises(ProtocolError):
        decode_target(data, expected_robot_id="paper3")


def test_mutated_bytes_are_never_accepted_with_other_values_than_the_python_decoder(codec):
    rng = random.Random(11)
    accepted = rejected = 0
    for _ in range(3000):
        data = bytearray(_random_target(rng))
        for _ in range(rng.randint(1, 3)):
            kind = rng.random()
            if not data:
                data.append(rng.randrange(256))
            elif kind < 0.5:
                data[rng.randrange(len(data))] = rng.randrange(256)
            elif kind < 0.75:
                del data[rng.randrange(len(data)) :]
            else:
                data.insert(rng.randrange(len(data) + 1), rng.randrange(256))
        data = bytes(data)
        fast = codec.decode_target(data)
        if fast is None:
            rejected += 1
            continue
        accepted += 1
        assert fast == decode_target(data, expected_robot_id="paper3")
    assert accepted > 100 and rejected > 100  # both branches were exercised


def _with_client_ids(*ids: str) -> bytes:
    """A valid Target of paper3 whose client_id field occurs once per id (protobuf: the last wins)."""
    base = pb.Target(
        protocol_version=2, robot_id="paper3", sequence=5, z_mm=150.0, qw=1.0
    ).SerializeToString()
    return base + b"".join(bytes([0x62, len(i.encode())]) + i.encode() for i in ids)


@pytest.mark.parametrize(
    "ids, why",
    [
        ((), "missing"),
        (("",), "empty"),
        (("c" * 65,), "over 64"),
        (("a/b",), "a slash"),
        (("ok", "a b"), "the last one is bad"),
        (("a b", "ok"), "an earlier one is bad: protobuf checks each, the C decoder refuses it"),
    ],
)
def test_targets_without_a_valid_client_id_are_left_to_the_python_decoder(codec, ids, why):
    data = _with_client_ids(*ids)
    assert codec.decode_target(data) is None, why
    try:
        decoded = decode_target(data, expected_robot_id="paper3")
    except ProtocolError:
        return
    assert decoded.client_id == "ok"  # the one Python accepts: an earlier bad id, a later good one


def test_a_repeated_valid_client_id_decodes_to_the_last_in_both_decoders(codec):
    data = _with_client_ids("first", "x" * 64)
    fast = codec.decode_target(data)
    assert fast is not None and fast.client_id == "x" * 64
    assert fast == decode_target(data, expected_robot_id="paper3")


def test_a_v1_target_is_never_accepted_by_the_compiled_decoder(codec):
    v1 = pb.Target(protocol_version=1, robot_id="paper3", sequence=5, z_mm=150.0, qw=1.0).SerializeToString()
    assert codec.decode_target(v1) is None
