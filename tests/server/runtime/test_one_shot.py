"""One-shot solve queries: the solver's exact answer, searched like a far jump, the same however the
search is spread over ticks, EXPIRED only when the query asks for a maximum age."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from pdqik.proto.codec import decode_solution, decode_target, encode_target
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.server.core.search import random_configuration
from pdqik.server.core.solver import INITIAL_GUESS_RAD, IkSolver
from pdqik.server.runtime.compiled_wire import WireCodec
from pdqik.server.runtime.one_shot import QUERY_START_EVALUATIONS, OneShot, OneShotSearch, query_solver

STRAIGHT = (INITIAL_GUESS_RAD,) * 6
#: The query that failed on a slow machine while the stream's budget was timed at start-up.
FAR_REACHABLE = Pose((5.0, 5.0, 160.0))


def _query(pose: Pose, max_age_ms: float = 0.0):
    return decode_target(encode_target("paper3", 1, pose, 0, "q1", max_age_ms), expected_robot_id="paper3")


def _one_shot(robot, held=STRAIGHT, rejected=None):
    return OneShot(robot, WireCodec(robot), lambda: held, (rejected or []).append)


def _answer(one: OneShot, target, end_in_ns: int = 10**9, max_steps: int = 10_000):
    data = one.begin(target, time.monotonic_ns())
    steps = 0
    while data is None and one.busy and steps < max_steps:
        data = one.step(time.monotonic_ns() + end_in_ns)
        steps += 1
    return data, steps


def test_a_far_reachable_pose_from_the_straight_robot_is_answered_ok(paper_robot):
    data, _ = _answer(_one_shot(paper_robot), _query(FAR_REACHABLE))
    sol = decode_solution(data)
    assert (sol.status, sol.solve_status) == (WireStatus.OK, WireStatus.OK)
    assert sol.position_error_mm < 1e-5 and sol.deadline_us == 0.0 and sol.client_id == "q1"


def test_the_answer_is_the_same_however_the_search_is_spread_over_ticks(paper_robot):
    rng = np.random.default_rng(3)
    solver = query_solver(paper_robot)
    for _ in range(25):
        held = tuple(random_configuration(paper_robot, rng, 0.9))
        goal = tuple(random_configuration(paper_robot, rng, 0.9))
        fk = IkSolver(paper_robot)  # its compiled forward kinematics: the pose of ``goal``
        q = fk.forward_dq(goal)
        pose = Pose(tuple(fk.tip_position_mm(goal)), tuple(float(v) for v in q[:4]))
        whole = OneShotSearch(solver, pose, held)
        whole.advance(10_000)
        a = tuple(solver.raw_output())
        sliced = OneShotSearch(solver, pose, held)
        while not sliced.advance(1):
            pass
        assert tuple(solver.raw_output()) == a  # bit for bit
        assert whole.code == sliced.code


def test_one_tick_runs_one_start_when_its_budget_is_spent_and_the_answer_does_not_change(paper_robot):
    far = _query(Pose((-60.0, 80.0, 90.0)))
    slow, slow_steps = _answer(_one_shot(paper_robot), far, end_in_ns=-1)  # every tick's budget spent
    fast, fast_steps = _answer(_one_shot(paper_robot), far, end_in_ns=10**9)
    a, b = decode_solution(slow), decode_solution(fast)
    assert slow_steps >= fast_steps
    for field in ("status", "x_mm", "y_mm", "z_mm", "qw", "position_error_mm", "iterations"):
        assert getattr(a, field) == getattr(b, field), field
    assert [s.theta_rad for s in a.sections] == [s.theta_rad for s in b.sections]


def test_a_query_waiting_longer_than_its_maximum_age_is_expired_and_only_then(paper_robot):
    one = _one_shot(paper_robot)
    long_ago = time.monotonic_ns() - 1_000_000_000
    data = one.begin(_query(FAR_REACHABLE), long_ago)  # no maximum age: searched, however old
    for _ in range(1000):
        if data is not None or not one.busy:
            break
        data = one.step(time.monotonic_ns() + 10**9)
    assert data is not None and decode_solution(data).status == WireStatus.OK
    data = one.begin(_query(FAR_REACHABLE, max_age_ms=10.0), long_ago)
    sol = decode_solution(data)
    assert (sol.status, sol.solve_status) == (WireStatus.EXPIRED, WireStatus.UNSPECIFIED)
    assert math.isnan(sol.position_error_mm) and sol.max_age_ms == 10.0
    assert [s.theta_rad for s in sol.sections] == pytest.approx(list(STRAIGHT[0::2]))


def test_a_query_never_moves_the_configuration_it_starts_from(paper_robot):
    held = (0.2, 0.1, -0.3, 1.0, 0.1, -2.0)
    one = _one_shot(paper_robot, held=held)
    _answer(one, _query(FAR_REACHABLE))
    data, _ = _answer(one, _query(Pose((19.8, 0.0, 148.5))))
    assert decode_solution(data).status == WireStatus.OK
    assert held == (0.2, 0.1, -0.3, 1.0, 0.1, -2.0)  # the stream's, never written


def test_finite_coordinates_far_beyond_reach_are_answered_unreachable(paper_robot):
    data, _ = _answer(_one_shot(paper_robot), _query(Pose((1e300, 0.0, 0.0))))
    sol = decode_solution(data)
    assert sol.status == WireStatus.UNREACHABLE and sol.position_error_mm == pytest.approx(1e300)
    assert "beyond the robot's reach" in sol.message


def test_each_attempt_is_bounded_by_its_evaluation_cap(paper_robot):
    solver = query_solver(paper_robot)
    job = OneShotSearch(solver, Pose((0.0, 0.0, -100.0)), STRAIGHT)  # unreachable, no certificate
    assert solver.result_of(job.code).evaluations <= QUERY_START_EVALUATIONS + 14  # + a line search
