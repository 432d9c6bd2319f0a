"""What an approach that does not settle says: no answer at all, or the last status and its cause."""

from __future__ import annotations

import pytest

from pdqik.client.approach import SETTLED_STATUSES, approach_failure
from pdqik.client.solution import Solution
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus

POSE = Pose((19.8, 0.0, 148.5))


def _answer(status: WireStatus, sequence: int = 5) -> Solution:
    return Solution(
        sequence,
        status,
        status,
        (0.1,),
        (0.0,),
        ((0.0,),),
        (0.0, 0.0, 165.0),
        (1.0, 0.0, 0.0, 0.0),
        1.5,
        0.0,
        3,
        10.0,
        (),
        "why",
        None,
    )


def test_no_answer_to_the_approach_says_to_check_the_server():
    assert "no answer to the approach" in approach_failure(POSE, 5.0, None, 1)
    assert "check that the server is present" in approach_failure(POSE, 5.0, _answer(WireStatus.OK, 3), 4)


@pytest.mark.parametrize(
    "status, cause",
    [
        (WireStatus.EXPIRED, "latency or jitter of the link"),
        (WireStatus.DEADLINE_MISSED, "the server answered late"),
        (WireStatus.LIMITED, "still moving there at its motion limits"),
        (WireStatus.SEARCHING, "still searching"),
        (WireStatus.NOT_CONVERGED, "choose a nearer or reachable pose"),
    ],
)
def test_the_last_status_names_the_cause(status, cause):
    text = approach_failure(POSE, 5.0, _answer(status), 1)
    assert f"last status {status.name} (why)" in text and cause in text


def test_an_approach_settles_only_where_the_robot_holds_the_answer():
    assert {WireStatus.OK, WireStatus.AT_BOUND, WireStatus.UNREACHABLE} == SETTLED_STATUSES
