"""What a client takes from its robot's keys, over real Zenoh sessions: its own answers only,
the right encoding only, each fate into its ledger."""

from __future__ import annotations

import time

import pytest
import zenoh

from pdqik.client.inbox import Inbox
from pdqik.client.ledger import SequenceLedger
from pdqik.proto import encoding
from pdqik.proto.codec import decode_target, encode_error_reply, encode_target
from pdqik.proto.keys import RobotKeys
from pdqik.proto.messages import encode_solution
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.proto.values import SectionStateValues

from loopback import connecting_session, free_port, listening_session, wait_for

KEYS = RobotKeys.for_robot("arm1")


@pytest.fixture()
def rig():
    port = free_port()
    server, client = listening_session(port), connecting_session(port)
    ledger = SequenceLedger(64)
    for _ in range(10):
        ledger.next_sequence()
    inbox = Inbox("me", ledger)
    subs = [
        client.declare_subscriber(KEYS.solution, inbox.on_solution_sample),
        client.declare_subscriber(KEYS.error, inbox.on_error_sample),
    ]
    pubs = {
        "solution": server.declare_publisher(KEYS.solution, encoding=encoding.SOLUTION),
        "error": server.declare_publisher(KEYS.error, encoding=encoding.ERROR_REPLY),
        "raw": server.declare_publisher(KEYS.solution),
    }
    for pub in pubs.values():
        assert wait_for(lambda pub=pub: pub.matching_status.matching, 5.0)
    yield inbox, ledger, pubs
    del subs
    client.close()
    server.close()


def _solution(client_id: str, seq: int, superseded=()) -> bytes:
    target = decode_target(
        encode_target("arm1", seq, Pose((0.0, 0.0, 100.0)), time.monotonic_ns(), client_id)
    )
    return encode_solution(
        target,
        server_receive_time_ns=1,
        status=WireStatus.OK,
        solve_status=WireStatus.OK,
        sections=[SectionStateValues(0.1, 0.2)],
        achieved_pose=Pose((0.0, 0.0, 100.0)),
        position_error_mm=0.0,
        orientation_error_rad=0.0,
        iterations=1,
        solve_time_us=1.0,
        deadline_us=1000.0,
        superseded_sequences=superseded,
    )


def test_only_answers_with_this_clients_id_are_taken(rig):
    inbox, ledger, pubs = rig
    pubs["solution"].put(_solution("other", 3))  # another client's sequence 3
    pubs["solution"].put(_solution("me", 5, superseded=(4,)))
    assert wait_for(lambda: inbox.counts["solutions"], 5.0)
    assert wait_for(lambda: inbox.counts["others"], 5.0)
    assert inbox.latest.sequence == 5 and inbox.latest.client_id == "me"
    acc = ledger.accounting()
    assert (acc["answered"], acc["superseded"]) == (1, 1)  # sequence 3 stays this client's own


def test_a_payload_without_the_solution_encoding_is_counted_and_ignored(rig):
    inbox, _, pubs = rig
    pubs["raw"].put(_solution("me", 6))  # right bytes, no encoding: a v1 server's put
    assert wait_for(lambda: inbox.counts["wrong_encoding"], 5.0)
    assert inbox.latest is None and inbox.counts["solutions"] == 0


def test_a_rejection_of_this_client_is_its_last_error_and_its_fate(rig):
    inbox, ledger, pubs = rig
    pubs["error"].put(encode_error_reply("arm1", WireStatus.BUSY, "over the cap", 7, "other"))
    pubs["error"].put(encode_error_reply("arm1", WireStatus.BUSY, "over the cap", 7, "me"))
    assert wait_for(lambda: inbox.counts["errors"], 5.0)
    assert "status BUSY" in str(inbox.last_error) and ledger.accounting()["rejected"] == 1
    assert wait_for(lambda: inbox.counts["others"], 5.0)


def test_an_empty_solution_payload_never_reads_as_ok(rig):
    inbox, _, pubs = rig
    pubs["solution"].put(b"")
    time.sleep(0.2)
    assert inbox.latest is None  # an empty payload has client id "": not this client's
    assert zenoh.Encoding.ZENOH_BYTES != encoding.SOLUTION
