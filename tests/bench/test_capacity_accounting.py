"""A capacity run's accounting: every Target's fate once, misses, strays, the server's counters."""

from __future__ import annotations

from pdqik.bench.capacity_accounting import account, server_agreement, totals
from pdqik.bench.capacity_generator import PRIME_TARGETS, RobotLog
from pdqik.bench.capacity_targets import SEQUENCE_BASE
from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.status import WireStatus

EPOCH = 1_000_000
FIRST = SEQUENCE_BASE + PRIME_TARGETS  # the first measured sequence


def _solution(seq: int, status: WireStatus = WireStatus.OK, superseded=(), client="cap0", sent_ns=0) -> bytes:
    return pb.Solution(
        sequence=seq,
        status=int(status),
        superseded_sequences=list(superseded),
        client_id=client,
        client_send_time_ns=sent_ns,
    ).SerializeToString()


def _error(seq: int, client="cap0") -> bytes:
    return pb.ErrorReply(sequence=seq, status=int(WireStatus.BUSY), client_id=client).SerializeToString()


def _log(sent: int) -> RobotLog:
    log = RobotLog("lt0", "cap0", first_sequence=FIRST, sent=sent, primed=PRIME_TARGETS)
    log.solutions = [(0, _solution(SEQUENCE_BASE + k)) for k in range(PRIME_TARGETS)]  # priming: left out
    return log


def test_every_sent_target_has_one_fate_and_the_round_trip_runs_from_the_client_time():
    log = _log(sent=6)
    log.solutions += [
        (EPOCH + 500_000, _solution(FIRST, sent_ns=100_000)),  # sent at EPOCH + 100 us
        (
            EPOCH + 900_000,
            _solution(FIRST + 2, WireStatus.DEADLINE_MISSED, superseded=[FIRST + 1], sent_ns=300_000),
        ),
        (EPOCH + 900_000, _solution(FIRST + 3, WireStatus.EXPIRED, sent_ns=400_000)),
        (0, _solution(FIRST + 3, client="someone-else")),  # another client's answer is not ours
    ]
    log.errors = [_error(FIRST + 4)]
    fates = account(log, EPOCH)
    assert (fates.answered, fates.superseded, fates.rejected, fates.lost) == (3, 1, 1, 1)
    assert (fates.missed, fates.expired) == (2, 1)
    assert fates.statuses == {"DEADLINE_MISSED": 1, "OK": 1, "EXPIRED": 1}
    assert fates.round_trip_us == [400.0, 600.0, 500.0]
    assert fates.closes and fates.as_dict()["round_trip_us"]["count"] == 3


def test_a_repeated_answer_or_one_for_a_sequence_never_sent_breaks_the_accounting():
    log = _log(sent=2)
    log.solutions += [(0, _solution(FIRST)), (0, _solution(FIRST)), (0, _solution(FIRST + 1))]
    fates = account(log, EPOCH)
    assert fates.duplicates == 1 and not fates.closes
    log = _log(sent=2)
    log.solutions += [(0, _solution(FIRST + 7, superseded=[FIRST]))]
    fates = account(log, EPOCH)
    assert fates.strays == 1 and not fates.closes
    log = _log(sent=1)
    log.solutions += [(0, b"\xff\xff\xff")]
    assert account(log, EPOCH).undecodable == 1


def test_a_superseded_target_answered_later_counts_as_answered_only():
    log = _log(sent=2)
    log.solutions += [(0, _solution(FIRST + 1, superseded=[FIRST])), (0, _solution(FIRST))]
    fates = account(log, EPOCH)
    assert (fates.answered, fates.superseded, fates.lost) == (2, 0, 0) and fates.closes


def test_the_totals_add_the_robots_up_and_pool_their_round_trips():
    a, b = _log(sent=2), RobotLog("lt1", "cap1", first_sequence=FIRST, sent=3, skipped=4)
    a.solutions += [(EPOCH + 1000, _solution(FIRST)), (EPOCH + 3000, _solution(FIRST + 1))]
    b.solutions += [(EPOCH + 2000, _solution(FIRST, client="cap1"))]
    t = totals([account(a, EPOCH), account(b, EPOCH)])
    assert t.targets["sent"] == 5 and t.targets["answered"] == 3 and t.targets["lost"] == 2
    assert t.targets["skipped"] == 4
    assert t.round_trip_us["count"] == 3 and t.round_trip_us["p50"] == 2.0
    assert t.worst_robot_p99_us is not None and t.closes


def test_the_server_agrees_exactly_when_nothing_was_lost_and_bounds_it_otherwise():
    log = _log(sent=3)
    log.solutions += [(0, _solution(FIRST + 1, superseded=[FIRST])), (0, _solution(FIRST + 2))]
    fates = account(log, EPOCH)
    server = {"received": 3 + PRIME_TARGETS, "answered": 2 + PRIME_TARGETS, "superseded": 1}
    assert server_agreement(fates, server)["agrees"]
    assert not server_agreement(fates, {**server, "answered": 3 + PRIME_TARGETS})["agrees"]
    lossy = _log(sent=3)
    lossy.solutions += [(0, _solution(FIRST + 2, superseded=[FIRST]))]  # FIRST + 1: lost
    fates = account(lossy, EPOCH)
    assert fates.lost == 1
    assert server_agreement(fates, server)["agrees"]  # it answered one we never saw
    assert not server_agreement(fates, {**server, "received": 1})["agrees"]
    assert not server_agreement(fates, {})["agrees"]  # no counters at all


def test_priming_targets_are_accounted_apart_and_one_superseded_by_the_run_counts_for_the_server():
    log = RobotLog("lt0", "cap0", first_sequence=FIRST + 1, sent=2, primed=PRIME_TARGETS + 1)
    log.solutions = [(0, _solution(SEQUENCE_BASE + k)) for k in range(PRIME_TARGETS)]  # the last: pending
    log.solutions += [(0, _solution(FIRST + 1, superseded=[FIRST])), (0, _solution(FIRST + 2))]
    fates = account(log, EPOCH)
    assert (fates.answered, fates.superseded, fates.lost, fates.strays) == (2, 0, 0, 0) and fates.closes
    assert fates.primed == {"sent": 4, "answered": 3, "superseded": 1, "rejected": 0, "lost": 0}
    server = {"received": 6, "answered": 5, "superseded": 1}
    assert server_agreement(fates, server)["agrees"]
    resent = RobotLog("lt0", "cap0", first_sequence=FIRST + 1, sent=1, primed=PRIME_TARGETS + 1)
    resent.solutions = [(0, _solution(SEQUENCE_BASE + k)) for k in (0, 2, 3)]  # one priming Target lost
    resent.solutions += [(0, _solution(FIRST + 1))]
    fates = account(resent, EPOCH)
    assert fates.primed["lost"] == 1 and fates.lost == 0
    assert server_agreement(fates, {"received": 5, "answered": 4, "superseded": 0})["agrees"]  # a bound
    assert not server_agreement(fates, {"received": 3, "answered": 4, "superseded": 0})["agrees"]
