"""The exchange of docs/protocol.md against a live server: the page's Target is answered with a
Solution of the page's fields in the page's order, and every message on the wire carries its
encoding."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
import zenoh

from pdqik.client.connection import ClientOptions, RobotClient
from pdqik.proto import encoding
from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.codec import encode_target
from pdqik.proto.pose import Pose
from pdqik.server.core.robot import load_robot

from docs_scripts import load_docs_script
from loopback import connecting_session, drain, wait_for
from server_process import ANSWERS_NOT_TIMING, STARTUP_S, ServerProcess

pytestmark = pytest.mark.system

REPO = Path(__file__).resolve().parents[2]
FIFO = zenoh.handlers.FifoChannel
#: A bound on what takes a few ticks or one status report, far beyond a working machine's stalls, s.
PATIENCE_S = 30.0
ENCODING_OF_LEAF = {
    "target": encoding.TARGET,
    "solution": encoding.SOLUTION,
    "error": encoding.ERROR_REPLY,
    "status": encoding.SERVER_STATUS,
}


def _layout(data: bytes, script) -> list[str]:
    """The fields of a serialized Solution in order (names with their nesting, and wire types)."""
    return [
        row[2] for row in script.walk(data, pb.Solution.DESCRIPTOR) if "[" not in row[2].split(" ")[0][-4:]
    ]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with ServerProcess(tmp_path_factory.mktemp("exchange"), ["paper3.toml"], *ANSWERS_NOT_TIMING) as proc:
        yield proc


def test_the_pages_target_gets_a_solution_with_the_pages_fields_in_the_pages_order(server):
    script = load_docs_script("protocol_bytes")
    robot = load_robot(script.ROBOT_FILE)
    session = connecting_session(server.port)
    try:
        alive = session.liveliness().declare_subscriber("pdq/paper3/alive", FIFO(4), history=True)
        assert wait_for(alive.try_recv, STARTUP_S) is not None, server.log()
        solutions = session.declare_subscriber("pdq/paper3/solution", FIFO(1 << 14))
        pub = session.declare_publisher("pdq/paper3/target", encoding=encoding.TARGET)
        assert wait_for(lambda: pub.matching_status.matching, 10.0)
        pub.put(script.example_target(robot))  # the page's bytes, sequence 1
        data = wait_for(solutions.try_recv, PATIENCE_S).payload.to_bytes()  # as the server wrote it
        answer = pb.Solution.FromString(data)
        assert answer.sequence == 1 and answer.client_id == script.CLIENT_ID
        pose = script.example_pose(robot)
        for sequence in range(2, 3002):  # the robot moves there within its motion limits: then OK
            if answer.status == pb.STATUS_OK:
                break
            pub.put(encode_target("paper3", sequence, pose, time.monotonic_ns(), script.CLIENT_ID))
            data = wait_for(solutions.try_recv, PATIENCE_S).payload.to_bytes()
            answer = pb.Solution.FromString(data)
            time.sleep(0.001)
        assert answer.status == pb.STATUS_OK, answer.message
    finally:
        session.close()
    ours = _layout(script.example_solution(robot), script)
    assert _layout(data, script) == ours
    assert ours[:3] == [
        "protocol_version (field 1, varint)",
        "robot_id (field 2, length-delimited)",
        "sequence (field 3, varint)",
    ]


def test_every_put_and_reply_on_the_wire_carries_its_messages_encoding(server):
    watcher = connecting_session(server.port)
    try:
        everything = watcher.declare_subscriber("pdq/**", FIFO(1 << 16))
        with RobotClient(ClientOptions("paper3", transport=server.transport())) as client:
            client.wait_for_server(STARTUP_S)
            for _ in range(50):
                client.send_target(Pose((19.8, 0.0, 148.5)))
                time.sleep(0.002)
            client._publisher.put(b"\x00not a target")  # answered by an ErrorReply on the error key
            client.info(timeout_s=PATIENCE_S)  # the client checks the replies' encodings itself
            client.solve(Pose((19.8, 0.0, 148.5)), timeout_s=PATIENCE_S)
        samples, deadline = [], time.monotonic() + PATIENCE_S
        for _ in range(10_000):  # until every kind was seen (status reports: 10 Hz), bounded
            samples += drain(everything, 0.1)
            leaves = {str(sample.key_expr).rsplit("/", 1)[-1] for sample in samples}
            if leaves >= set(ENCODING_OF_LEAF) or time.monotonic() >= deadline:
                break
    finally:
        watcher.close()
    seen = {}
    for sample in samples:
        leaf = str(sample.key_expr).rsplit("/", 1)[-1]
        seen[leaf] = seen.get(leaf, 0) + 1
        assert encoding.matches(sample.encoding, ENCODING_OF_LEAF[leaf]), (leaf, str(sample.encoding))
    assert set(seen) == set(ENCODING_OF_LEAF), seen
