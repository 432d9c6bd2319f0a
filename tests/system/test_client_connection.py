"""RobotClient against a real server on loopback: stream, queries, presence, errors."""

from __future__ import annotations

import math
import threading
import time

import pytest

from pdqik.client.connection import ClientOptions, RobotClient
from pdqik.client.errors import (
    ApproachTimeoutError,
    ClientOptionsError,
    RequestTimeoutError,
    ServerBusyError,
    ServerRejectedError,
    ServerUnreachableError,
)
from pdqik.proto import encoding
from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.errors import InvalidTargetError
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.proto.transport import TransportOptions
from pdqik.proto.version import PROTOCOL_VERSION
from pdqik.server.core import kinematics as kin

from loopback import free_port, wait_for
from server_process import ANSWERS_NOT_TIMING, APPROACH_S, STARTUP_S, ServerProcess
from streaming import stream_windowed

pytestmark = pytest.mark.system

#: A one-shot solve is searched a few starts per tick: a bound far beyond its ticks, s.
SOLVE_TIMEOUT_S = 30.0


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    # the answers are checked here, not their timing: none is late or expired on a loaded machine
    with ServerProcess(tmp_path_factory.mktemp("client"), ["paper3.toml"], *ANSWERS_NOT_TIMING) as proc:
        yield proc


@pytest.fixture
def client(server):
    with RobotClient(ClientOptions("paper3", transport=server.transport())) as c:
        c.wait_for_server(STARTUP_S)
        yield c


def test_streamed_targets_come_back_as_solutions_that_reach_them(client, paper_robot):
    client.approach(Pose((19.8, 0.0, 148.5)), timeout_s=APPROACH_S)
    sent = []
    for a in (0.0, 0.001, 0.002):  # 0.02 mm steps, paced (5 ms): within the motion limits
        sent.append(client.send_target(Pose((19.8 * math.cos(a), 19.8 * math.sin(a), 148.5))))
        time.sleep(0.005)
    assert wait_for(lambda: client.latest_solution() and client.latest_solution().sequence == sent[-1], 5.0)
    sol = client.latest_solution()
    assert sol.status == WireStatus.OK
    pos, _ = kin.tip_pose(
        paper_robot, [v for pair in zip(sol.theta_rad, sol.phi_rad, strict=False) for v in pair]
    )
    assert math.dist(pos, sol.tip_position_mm) < 1e-9
    assert sol.position_error_mm < 1e-4
    assert len(sol.cable_displacement_mm) == 3 and all(len(row) == 3 for row in sol.cable_displacement_mm)
    assert sol.round_trip.round_trip_us > 0 and sol.round_trip.server_time_us >= 0


def test_approach_streams_until_the_robot_has_moved_there_within_its_limits(client):
    client.approach(Pose((19.8, 0.0, 148.5)), timeout_s=APPROACH_S)
    first = client.last_sequence
    sol = client.approach(Pose((-40.0, 0.0, 140.0)), timeout_s=APPROACH_S)
    assert sol.status == WireStatus.OK and sol.position_error_mm < 1e-4
    # 60 mm across at 20 mm/s of cable and 2 rad/s of bending takes many ticks, not one
    assert client.last_sequence - first > 50


def test_approach_settles_on_unreachable_where_the_robot_holds_the_nearest_tip(client):
    sol = client.approach(Pose((0.0, 0.0, 200.0)), timeout_s=APPROACH_S)  # 35 mm above the straight tip
    assert sol.status == WireStatus.UNREACHABLE
    assert sol.position_error_mm == pytest.approx(35.0, abs=0.1)


def test_an_approach_that_does_not_settle_in_time_names_the_last_status(client):
    client.approach(Pose((19.8, 0.0, 148.5)), timeout_s=APPROACH_S)
    # 60 mm across takes the motion limits about half a second of real time on any machine, so
    # it cannot settle within 0.1 s; the error names the last answer's status, or that none came
    # (a loaded machine may answer nothing that soon)
    with pytest.raises(
        ApproachTimeoutError,
        match=r"did not settle within 0.1 s: last status (LIMITED|SEARCHING)|no answer .* within 0.1 s",
    ):
        client.approach(Pose((-40.0, 0.0, 140.0)), timeout_s=0.1)
    with pytest.raises(ClientOptionsError, match=r"allowed timeout_s >= 0 s and rate_hz > 0 Hz"):
        client.approach(Pose((-40.0, 0.0, 140.0)), rate_hz=0.0)
    client.approach(Pose((19.8, 0.0, 148.5)), timeout_s=APPROACH_S)


def test_accounting_closes_after_a_short_stream(client):
    # a few targets in flight at a time: no queue can overflow, so none may be lost on any machine
    stream_windowed([client], ([Pose((10.0 + 0.01 * k, 0.0, 150.0))] for k in range(200)))
    acc = client.accounting()
    assert acc["sent"] == 200
    assert acc["sent"] == acc["answered"] + acc["superseded"] + acc["lost"]
    assert acc["lost"] == 0


def test_solve_and_info_queries(client):
    info = client.info()
    assert info.robot_id == "paper3" and info.total_length_mm == pytest.approx(165.0)
    assert [s.length_mm for s in info.sections] == [55.0, 55.0, 55.0]
    # the maximum age is this server's --max-age-ms (ANSWERS_NOT_TIMING)
    assert (info.contract_revision, info.max_target_age_ms, info.client_idle_s) == (3, 10_000.0, 10.0)
    sol = client.solve(Pose((5.0, 5.0, 160.0)), timeout_s=SOLVE_TIMEOUT_S)
    assert sol.status == WireStatus.OK and sol.position_error_mm <= info.ok_position_tolerance_mm
    assert sol.orientation_error_rad <= info.ok_orientation_tolerance_rad


def test_a_far_solve_query_is_searched_and_answered_ok_without_moving_the_robot(client, paper_robot):
    client.approach(Pose((19.8, 0.0, 148.5)), timeout_s=APPROACH_S)
    before = client.latest_solution()
    far = [(0.9, 2.5, -0.8, 0.3, 0.7, -1.0), (-1.2, 0.2, 1.1, 2.0, 0.4, 3.0)]  # reachable by construction
    poses = [Pose((5.0, 5.0, 160.0))] + [
        Pose(tuple(map(float, p)), tuple(map(float, q)))
        for p, q in (kin.tip_pose(paper_robot, x) for x in far)
    ]
    for pose in poses:
        sol = client.solve(pose, timeout_s=SOLVE_TIMEOUT_S)
        assert sol.status == WireStatus.OK, sol.message
    client.send_target(Pose((19.8, 0.0, 148.5)))
    after = wait_for(lambda: (s := client.latest_solution()).sequence > before.sequence and s, 5.0)
    assert after.status == WireStatus.OK and after.theta_rad == pytest.approx(before.theta_rad, abs=1e-9)


def test_a_solve_query_far_beyond_reach_is_unreachable_not_an_error(client):
    sol = client.solve(Pose((1e300, 0.0, -1e300)), timeout_s=SOLVE_TIMEOUT_S)
    assert sol.status == WireStatus.UNREACHABLE and sol.position_error_mm > 1e299


def test_a_client_refused_for_capacity_is_told_busy_by_name(server):
    options = [ClientOptions("paper3", transport=server.transport()) for _ in range(9)]
    clients = [RobotClient(o) for o in options]
    try:
        for c in clients:
            c.wait_for_server(STARTUP_S)
        operators, ninth = clients[:8], clients[8]
        pose = Pose((19.8, 0.0, 148.5))
        for c in operators:  # eight operators steer: each has a target accepted
            c.approach(pose, timeout_s=APPROACH_S)

        def operators_then_ninth() -> bool:
            # the eight put just before each of the ninth's targets, from this one thread: when
            # it arrives, none of them has been silent (a slot yields after 1 s of silence), on
            # a fast machine or on one that stalled this process for seconds
            for c in operators:
                c.send_target(pose)
            ninth.send_target(pose)
            return isinstance(ninth.inbox.last_error, ServerBusyError)

        assert wait_for(operators_then_ninth, STARTUP_S), ninth.inbox.counts
        for c in operators:
            c.send_target(pose)
        with pytest.raises(ServerBusyError, match=r"status BUSY.*is steered by 8 clients, the cap"):
            ninth.approach(pose, timeout_s=0.0)  # what approach() reports: BUSY, not absence
        assert ninth.latest_solution() is None  # never served
    finally:
        for c in clients:
            c.close()


def test_a_malformed_target_is_refused_before_it_is_sent(client):
    with pytest.raises(InvalidTargetError, match=r"has norm 2; allowed is 1"):
        client.solve(Pose((0.0, 0.0, 150.0), (2.0, 0.0, 0.0, 0.0)), timeout_s=5.0)


def test_a_query_the_server_rejects_raises_with_its_status_and_reason(client):
    bad = pb.Target(
        protocol_version=PROTOCOL_VERSION, robot_id="paper3", sequence=77, z_mm=150.0, qw=2.0, client_id="c1"
    )
    with pytest.raises(ServerRejectedError, match=r"server rejected the request") as info:
        client._query(client.keys.solve, bad.SerializeToString(), 5.0, encoding.SOLUTION)
    assert info.value.status == WireStatus.INVALID_TARGET and info.value.sequence == 77


def test_status_reports_arrive(client):
    assert wait_for(client.latest_status, 3.0)
    assert client.latest_status().robot_id == "paper3"


def test_presence_events_follow_the_server_coming_and_going(tmp_path):
    port = free_port()
    events: list[bool] = []
    seen = threading.Event()

    def on_presence(present: bool) -> None:
        events.append(present)
        seen.set()

    opts = ClientOptions(
        "paper3", transport=TransportOptions(role="client", connect=(f"tcp/127.0.0.1:{port}",))
    )
    with RobotClient(opts, on_presence=on_presence) as c:
        assert not c.server_present
        with ServerProcess(tmp_path, ["paper3.toml"], port=port):
            c.wait_for_server(STARTUP_S)
            assert c.server_present and events[-1] is True
        assert wait_for(lambda: not c.server_present, 5.0)
        assert events[-1] is False


def test_no_server_is_a_named_error(tmp_path):
    opts = ClientOptions(
        "paper3", transport=TransportOptions(role="client", connect=(f"tcp/127.0.0.1:{free_port()}",))
    )
    with RobotClient(opts) as c:
        with pytest.raises(ServerUnreachableError, match=r"no server serves robot 'paper3'.*nothing listens"):
            c.wait_for_server(0.2)
        with pytest.raises(RequestTimeoutError, match=r"no reply on 'pdq/paper3/info'"):
            c.info(timeout_s=0.2)


def test_bad_client_options_are_named_errors():
    with pytest.raises(ClientOptionsError, match=r"open_timeout_s = -1"):
        ClientOptions("paper3", open_timeout_s=-1)
    with pytest.raises(ClientOptionsError, match=r"client_id is .*other characters"):
        ClientOptions("paper3", client_id="a b")
