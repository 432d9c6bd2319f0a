"""pdq-server as a real process on loopback: tracking, bad input, bursts, queries, several robots,
a recording of every answer, and a clean exit on SIGINT (test_server_lifecycle: deadline misses,
SIGTERM, starts and usage errors)."""

from __future__ import annotations

import json
import math
import os
import signal
import time

import numpy as np
import pytest

from pdqik.common.target_paths import circle
from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.codec import decode_error_reply, decode_robot_info, decode_solution, encode_target
from pdqik.proto.keys import RobotKeys
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.server.core import kinematics as kin
from pdqik.server.core.dual_quaternion import rotation_angle_rad
from pdqik.server.core.tendons import cable_displacements_mm

from loopback import drain, endpoint, wait_for
from rrd_reading import Recording
from server_process import ANSWERS_NOT_TIMING
from server_session import PATIENCE_S, Robot, Server

pytestmark = pytest.mark.system


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    srv = Server(
        tmp_path_factory.mktemp("server"),
        ["paper3.toml", "uniform4.toml"],
        "--stale-ms",
        "300",
        "--status-hz",
        "20",
        *ANSWERS_NOT_TIMING,  # these tests check the answers, not their timing: none late, none expired
    )
    try:
        srv.alive_keys = srv.wait_alive(2)
        yield srv
        srv.proc.send_signal(signal.SIGINT)
        srv.proc.wait(timeout=10)
        assert srv.proc.returncode == 0, srv.log()
    finally:
        srv.close()


@pytest.fixture(scope="module")
def paper(server):
    return Robot(server, "paper3")


def test_both_robots_announce_liveliness_under_their_own_prefix(server):
    assert server.alive_keys == {"pdq/paper3/alive", "pdq/uniform4/alive"}
    lines = ("serving paper3 under pdq/paper3/*", "serving uniform4 under pdq/uniform4/*")
    # each line is written just after its token is declared: a client may see the token first
    assert wait_for(lambda: all(line in server.log() for line in lines), PATIENCE_S), server.log()
    log = server.log()
    assert f"INFO Zenoh session listening on {endpoint(server.port)}" in log  # where clients connect


def test_tracks_the_papers_circle_checked_with_our_forward_kinematics(paper_robot, paper):
    path = circle(paper_robot.total_length_mm, step_mm=0.5)
    poses = path.poses()[::2]
    on_the_way = set()
    for k, row in enumerate(poses):  # each pose held (OK), reached within the motion limits
        sol, statuses = paper.settle(Pose(tuple(row[:3]), tuple(row[3:])))
        if k:  # the first comes from wherever the robot was
            on_the_way.update(statuses)
        assert sol.status == WireStatus.OK, sol.message
        config = [v for s in sol.sections for v in (s.theta_rad, s.phi_rad)]
        position, quat = kin.tip_pose(paper_robot, config)
        assert np.linalg.norm(position - row[:3]) < 1e-4
        assert rotation_angle_rad(quat, row[3:]) < 1e-5
        assert np.linalg.norm(position - [sol.x_mm, sol.y_mm, sol.z_mm]) < 1e-6
        cables = cable_displacements_mm(paper_robot, config)
        got = [list(s.cable_displacement_mm) for s in sol.sections]
        np.testing.assert_allclose(np.concatenate(got), np.concatenate(cables), atol=1e-9)
    assert len(poses) > 50
    # 1 mm steps are followed at the motion limits (LIMITED on the way), never a far search
    assert on_the_way <= {WireStatus.LIMITED}, on_the_way


def _raw(robot_id="paper3", **fields):
    base = dict(
        protocol_version=2, robot_id=robot_id, sequence=900, x_mm=19.8, z_mm=148.5, qw=1.0, client_id="c1"
    )
    base.update(fields)
    return pb.Target(**base).SerializeToString()


@pytest.mark.parametrize(
    "payload, status",
    [
        (b"\x00garbage\xff", WireStatus.DECODE_ERROR),
        (_raw(protocol_version=7), WireStatus.UNSUPPORTED_VERSION),
        (_raw(y_mm=math.nan), WireStatus.INVALID_TARGET),
        (_raw(x_mm=-math.inf), WireStatus.INVALID_TARGET),
        (_raw(qw=0.5), WireStatus.INVALID_TARGET),
        (_raw(robot_id="ghost"), WireStatus.UNKNOWN_ROBOT),
    ],
    ids=["undecodable", "version", "nan", "inf", "quaternion", "unknown-robot"],
)
def test_bad_input_gets_a_status_and_a_message(paper, payload, status):
    paper.pub.put(payload)
    err = paper.error()
    assert err.status == status and len(err.message) > 30, err


def test_a_v1_client_is_told_to_upgrade_and_reads_the_status_with_its_own_numbers(paper):
    v1 = pb.Target(protocol_version=1, robot_id="paper3", sequence=11, z_mm=150.0, qw=1.0)  # no client_id
    paper.pub.put(v1.SerializeToString())
    err = paper.error()
    assert err.status == WireStatus.UNSUPPORTED_VERSION == 6  # 6 in protocol 1 as well
    assert "protocol_version 1" in err.message and "upgrade the client to protocol 2" in err.message
    assert err.sequence == 11 and err.client_id == ""


def test_an_empty_payload_is_a_decode_error_never_an_ok(paper):
    paper.pub.put(b"")
    err = paper.error()
    assert err.status == WireStatus.DECODE_ERROR and "empty payload" in err.message


def test_a_target_for_a_robot_served_nowhere_is_answered_unknown_robot(server):
    ghost = Robot(server, "ghost")  # the server's wildcard subscriber matches this key
    ghost.send(77, Pose((0.0, 0.0, 100.0)))
    err = ghost.error()
    assert err.status == WireStatus.UNKNOWN_ROBOT and err.sequence == 77
    assert "'ghost'" in err.message and "paper3" in err.message and "uniform4" in err.message
    assert wait_for(ghost.solutions.try_recv, 0.3) is None


def _unknown_robot_barrier(server: Server, robot_id: str) -> None:
    """Returns once the server has answered a target for ``robot_id`` (served nowhere)
    UNKNOWN_ROBOT: it has then taken in every liveliness change this session declared before
    (declarations travel ahead of, or in order with, the data put after them), at that tick."""
    barrier = Robot(server, robot_id)
    barrier.send(1, Pose((0.0, 0.0, 100.0)))
    assert barrier.error(timeout_s=PATIENCE_S).status == WireStatus.UNKNOWN_ROBOT


def test_a_robot_served_by_another_server_gets_no_unknown_robot_reply(server):
    token = server.client.liveliness().declare_token(RobotKeys.for_robot("elsewhere").alive)
    try:
        other = Robot(server, "elsewhere")
        _unknown_robot_barrier(server, "nobody1")  # the server knows of the token now
        other.send(5, Pose((0.0, 0.0, 100.0)))
        _unknown_robot_barrier(server, "nobody2")  # an error for target 5 would be here by now
        assert other.errors.try_recv() is None
    finally:
        token.undeclare()
    _unknown_robot_barrier(server, "nobody3")  # the token's end has reached the server
    other.send(6, Pose((0.0, 0.0, 100.0)))  # token gone: nobody serves it any more
    assert other.error().status == WireStatus.UNKNOWN_ROBOT


def test_a_nearly_unit_quaternion_is_normalised_and_a_far_target_is_unreachable(paper):
    paper.settle(Pose((19.8, 0.0, 148.5)))
    paper.pub.put(_raw(sequence=901, qw=1.0008))
    assert paper.solution().status == WireStatus.OK
    sol, _ = paper.settle(Pose((0.0, 400.0, 0.0)))
    assert sol.status == WireStatus.UNREACHABLE and "mm beyond the robot's reach" in sol.message
    paper.settle(Pose((19.8, 0.0, 148.5)))  # back to the workspace for the next tests


def test_a_burst_of_10000_targets_is_accounted_for_and_the_server_keeps_its_rate(paper):
    drain(paper.status)
    first = 10_000
    t0 = time.monotonic()
    for seq in range(first, first + 10_000):
        paper.pub.put(encode_target("paper3", seq, Pose((19.8, 0.0, 148.5)), 0, client_id="c1"))
    sent_s = time.monotonic() - t0
    answered, superseded = set(), set()
    deadline = time.monotonic() + 60.0
    for _ in range(1_000_000):  # polls, bounded as the time is
        if len(answered | superseded) >= 10_000 or time.monotonic() >= deadline:
            break
        sample = paper.solutions.try_recv()
        if sample is None:
            time.sleep(0.001)
            continue
        sol = decode_solution(sample.payload.to_bytes())
        answered.add(sol.sequence)
        superseded.update(sol.superseded_sequences)
    assert answered | superseded == set(range(first, first + 10_000)), (
        f"{10_000 - len(answered | superseded)} unaccounted (sent in {sent_s:.3f} s)"
    )
    assert not answered & superseded
    paper.send(first + 10_000, Pose((19.8, 0.0, 148.5)))
    assert paper.solution(timeout_s=PATIENCE_S).sequence == first + 10_000
    # the status reports go on after the burst, and count it
    last = wait_for(lambda: (s := paper.latest_status()).last_sequence >= first + 10_000 and s, PATIENCE_S)
    assert last and last.superseded >= len(superseded), last


def test_info_and_solve_queries(paper_robot, paper, server):
    info = decode_robot_info(paper.query(paper.keys.info).ok.payload.to_bytes())
    assert info.robot_id == "paper3" and len(info.sections) == 3
    assert info.total_length_mm == pytest.approx(paper_robot.total_length_mm)
    other = decode_robot_info(paper.query(RobotKeys.for_robot("uniform4").info).ok.payload.to_bytes())
    assert other.robot_id == "uniform4" and len(other.sections) == 4
    target = encode_target("paper3", 5000, Pose((0.0, 19.8, 148.5)), 0, client_id="c1")
    sol = decode_solution(paper.query(paper.keys.solve, target).ok.payload.to_bytes())
    assert sol.sequence == 5000 and sol.status == WireStatus.OK and sol.position_error_mm < 1e-5
    bad = paper.query(paper.keys.solve, _raw(sequence=5001, qz=0.7))
    assert decode_error_reply(bad.err.payload.to_bytes()).status == WireStatus.INVALID_TARGET


def test_each_robot_has_its_own_counters(server, paper):
    other = Robot(server, "uniform4")
    sol, statuses = other.settle(Pose((0.0, 0.0, 210.0)))  # from the paper's start guess of 0.01 rad
    assert sol.status == WireStatus.OK
    n = len(statuses) + 1  # the targets it took: those on the way and the settled one
    theirs = wait_for(lambda: (s := other.latest_status()).received >= n and s, PATIENCE_S)
    mine = paper.latest_status()
    assert theirs and theirs.robot_id == "uniform4" and (theirs.received, theirs.answered) == (n, n)
    assert mine.robot_id == "paper3" and mine.received > 10_000


def test_rerun_save_records_one_frame_per_answered_target_with_the_reported_values(tmp_path, paper_robot):
    rrd = tmp_path / "run.rrd"
    # generous timing: this test is about recording every answer and its values, on any machine
    srv = Server(tmp_path, ["paper3.toml"], "--rerun", "save", str(rrd), *ANSWERS_NOT_TIMING, group=True)
    try:
        srv.wait_alive(1)
        robot = Robot(srv, "paper3")
        path = circle(paper_robot.total_length_mm, step_mm=0.5)
        poses = path.poses()[:200]
        solutions = []
        for seq, row in enumerate(poses, start=1):  # one at a time: none is superseded
            robot.send(seq, Pose(tuple(row[:3]), tuple(row[3:])))
            solutions.append(robot.solution())
        assert [s.sequence for s in solutions] == list(range(1, len(poses) + 1))
        os.killpg(srv.proc.pid, signal.SIGINT)  # Ctrl-C: the viewer's logger gets it too
        srv.proc.wait(timeout=10)
        assert srv.proc.returncode == 0, srv.log()
        stats = json.loads(srv.stats_path.read_text())
    finally:
        srv.close()
    answered = stats["robots"]["paper3"]["counters"]["answered"]
    assert answered == len(poses) == 200  # the warm-up's answers are neither counted nor recorded
    viewer = stats["viewer"]
    assert viewer["mode"] == "save" and viewer["error"] is None, viewer
    assert viewer["logger_priority"] in ("SCHED_IDLE", "nice 19")
    assert viewer["frames_recorded"] == answered and viewer["frames_dropped"] == 0
    rec = Recording(rrd)
    backbone = rec.column("/robots/paper3/backbone", "LineStrips3D:strips")
    assert len(backbone.values) == answered
    solve = rec.column("/robots/paper3/timing/solve_us", "Scalars:scalars")
    assert [v[0] for v in solve.values] == [s.solve_time_us for s in solutions]
    assert solve.times_ns.tolist() == [s.server_send_time_ns for s in solutions]
    assert np.all(np.diff(solve.ticks) >= 0)
    status = rec.column("/robots/paper3/health/status", "Scalars:scalars")
    assert [v[0] for v in status.values] == [float(s.status) for s in solutions]
    tip_error = rec.column("/robots/paper3/error/tip_mm", "Scalars:scalars")
    assert [v[0] for v in tip_error.values] == [s.position_error_mm for s in solutions]
    last = solutions[-1]
    config = [v for sec in last.sections for v in (sec.theta_rad, sec.phi_rad)]
    strips = np.array(backbone.values[-1])
    assert strips.shape[0] == paper_robot.n_sections
    np.testing.assert_allclose(strips[-1, -1], [last.x_mm, last.y_mm, last.z_mm], atol=1e-3)
    np.testing.assert_allclose(strips[-1, -1], kin.tip_pose(paper_robot, config)[0], atol=1e-3)
