"""The figures of `pdq-bench link`: the tip tracking error pairs each answer with the target that
commanded it, after the approach; issue 26's targets."""

from __future__ import annotations

import pytest

from pdqik.bench.link import targets_met, tracking_errors_mm
from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.codec import encode_target
from pdqik.proto.pose import Pose


def _target(seq: int, x: float, client: str = "h1") -> bytes:
    return encode_target("paper3", seq, Pose((x, 0.0, 150.0)), seq, client)


def _solution(seq: int, x: float, client: str = "h1") -> bytes:
    return pb.Solution(
        protocol_version=2, robot_id="paper3", sequence=seq, client_id=client, x_mm=x, y_mm=0.0, z_mm=150.0
    ).SerializeToString()


def test_each_answer_after_the_approach_is_measured_against_its_own_target():
    # approach: the first pose three times; then the loop moves on from sequence 4
    targets = [_target(s, 10.0) for s in (1, 2, 3)] + [_target(s, 10.0 + s) for s in (4, 5, 6, 7)]
    solutions = [_solution(2, 0.0), _solution(4, 13.5), _solution(6, 16.0), _solution(7, 16.0)]
    errors, unmatched = tracking_errors_mm(targets, solutions)
    assert errors == pytest.approx([0.5, 0.0, 1.0])  # 14 - 13.5, 16 - 16, 17 - 16; the approach's not
    assert unmatched == 0


def test_an_answer_whose_target_the_observer_missed_is_counted_not_guessed():
    targets = [_target(1, 10.0), _target(2, 11.0)]
    errors, unmatched = tracking_errors_mm(targets, [_solution(2, 11.0), _solution(3, 12.0)])
    assert errors == [0.0] and unmatched == 1


def test_issue_26_targets_need_the_approach_and_at_most_one_percent_expired_and_stale():
    good = {"answered": 1000, "expired": 10, "ticks": 1000, "stale_ticks": 10}
    assert all(targets_met({"haptic": good}).values())
    assert targets_met({"haptic": {**good, "expired": 11}})["expired_share"] is False
    assert targets_met({"haptic": {**good, "stale_ticks": 11}})["stale_share"] is False
    assert not any(targets_met({"haptic": None}).values())  # pdq-haptic failed (its approach)
