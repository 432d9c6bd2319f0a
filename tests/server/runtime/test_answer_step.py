"""The compiled answer step (answer_step.py, csrc/pdq_answer.c) against a Python reference: every
Solution of a seeded random stream carries what the Tracker's own answer and the tendon model
say, the statuses as the contract maps them; the telemetry it records counts every answer; its
bucket index is the histogram's."""

from __future__ import annotations

import ctypes
import math
import random
import time

import numpy as np
import pytest

from pdqik.common.statistics import MAX_TRACKED_NS, bucket_index
from pdqik.proto.codec import decode_solution, decode_target, encode_target
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.server.core.layout import OUTPUT_OFFSET
from pdqik.server.core.result import result_of_row
from pdqik.server.core.solver import IkSolver, SolverOptions
from pdqik.server.core.tendons import cable_displacements_mm
from pdqik.server.core.tracker import Motion, Tracker, TrackerOptions
from pdqik.server.runtime.answer import answer_message, beyond_reach_mm, solve_wire_status
from pdqik.server.runtime.gc_monitor import GcMonitor
from pdqik.server.runtime.responder import Responder

DEADLINE_NS = 5_000_000_000  # nothing misses: the statuses are the answers' own


def _responder(robot, tracker, sent: list) -> Responder:
    return Responder(
        robot,
        tracker,
        deadline_ns=DEADLINE_NS,
        publish_solution=sent.append,
        publish_error=sent.append,
        gc_monitor=GcMonitor(),
    )


def _tracker(robot):
    """Without motion limits, so that the answer does not depend on the time between answers."""
    return Tracker(IkSolver(robot, SolverOptions(max_evaluations=2000)), TrackerOptions(), limited=False)


def _poses(robot, rng: np.random.Generator, count: int):
    """A seeded stream: path steps, jumps, unreachable targets (too far, tip down)."""
    from pdqik.bench.robust_judge import tip_pose
    from pdqik.server.core.search import random_configuration

    target = tip_pose(robot, random_configuration(robot, rng, 0.7))
    for _ in range(count):
        kind = rng.random()
        if kind < 0.1:
            target = tip_pose(robot, random_configuration(robot, rng, 0.7))
        elif kind < 0.15:
            far = 1.2 * robot.total_length_mm * target[:3] / np.linalg.norm(target[:3])
            target = np.concatenate([far, target[3:]])
        elif kind < 0.2:
            target = np.concatenate([target[:3], [0.0, 1.0, 0.0, 0.0]])
        else:
            target = target.copy()
            target[:3] += rng.normal(0.0, 0.05, 3)
        yield Pose(tuple(target[:3]), tuple(target[3:]))


@pytest.mark.parametrize("seed", [5, 6])
def test_every_solution_is_the_trackers_answer_with_the_contracts_statuses(paper_robot, seed):
    sent = []
    responder = _responder(paper_robot, _tracker(paper_robot), sent)
    reference = _tracker(paper_robot)
    nx, statuses = 2 * paper_robot.n_sections, set()
    for k, pose in enumerate(_poses(paper_robot, np.random.default_rng(seed), 300), start=1):
        payload = encode_target("paper3", k, pose, time.monotonic_ns(), "c1")
        responder.answer([(payload, time.monotonic_ns())])
        sol = decode_solution(sent[-1])
        want = reference.answer(decode_target(payload).pose, 0.001)  # normalised as the server's
        row = tuple(want.row)
        status = {Motion.LIMITED: WireStatus.LIMITED, Motion.SEARCHING: WireStatus.SEARCHING}.get(
            want.motion, solve_wire_status(want.code)
        )
        assert (sol.sequence, sol.client_id, sol.status) == (k, "c1", status), k
        assert sol.solve_status == solve_wire_status(want.solve_code), k
        x = [v for s in sol.sections for v in (s.theta_rad, s.phi_rad)]
        assert x == list(row[:nx]), k  # bit for bit: the same compiled Tracker
        tip = (sol.x_mm, sol.y_mm, sol.z_mm, sol.qw, sol.qx, sol.qy, sol.qz)
        at = nx + OUTPUT_OFFSET["tip_position_mm"]
        assert tip[:3] == row[at : at + 3] and tip[3:] == row[nx : nx + 4], k
        assert sol.position_error_mm == row[nx + OUTPUT_OFFSET["position_error_mm"]], k
        assert sol.iterations == int(row[nx + OUTPUT_OFFSET["iterations"]]), k
        cables = cable_displacements_mm(paper_robot, row[:nx])
        for s, want_cables in zip(sol.sections, cables, strict=True):
            assert list(s.cable_displacement_mm) == pytest.approx(want_cables, abs=1e-12), k
        limits = paper_robot.max_bending_rad()
        assert sol.bending_margin_rad == pytest.approx(
            max(0.0, min(m - abs(t) for m, t in zip(limits, x[0::2], strict=False)))
        )
        assert sol.reach_margin_mm == pytest.approx(paper_robot.total_length_mm - math.hypot(*tip[:3]))
        message = (
            ""
            if status == WireStatus.OK
            else answer_message(
                want.motion,
                result_of_row(want.code, row),
                paper_robot.motion,
                beyond_reach_mm(pose.position_mm, paper_robot.total_length_mm),
            )
        )
        assert sol.message == message, k
        statuses.add(status)
    assert {WireStatus.OK, WireStatus.SEARCHING} <= statuses and len(statuses) >= 3


def test_the_step_records_every_answers_solve_time_age_and_receive_to_publish(paper_robot):
    sent = []
    responder = _responder(paper_robot, _tracker(paper_robot), sent)
    for k in range(1, 51):
        pose = Pose((19.8, 0.01 * k, 148.5))
        responder.answer([(encode_target("paper3", k, pose, time.monotonic_ns(), "c1"), time.monotonic_ns())])
    stats = responder.stats()  # the last answer's publish is recorded when the figures are read
    assert stats["counters"]["answered"] == len(sent) == 50
    for name in ("receive_to_publish_us", "age_at_publish_us", "solve_time_us"):
        assert stats[name]["count"] == 50, name
    assert 0.0 < stats["solve_time_us"]["p50"] <= stats["receive_to_publish_us"]["p50"]


def test_the_compiled_bucket_index_is_the_histograms_on_seeded_random_values(paper_robot):
    responder = _responder(paper_robot, _tracker(paper_robot), [])
    fn = responder.codec.library.pdqw_bucket_index
    fn.argtypes, fn.restype = [ctypes.c_int64], ctypes.c_int64
    rng = random.Random(9)
    edges = [-5, 0, 1, 127, 128, 129, 255, 256, 1 << 20, MAX_TRACKED_NS - 1, MAX_TRACKED_NS, 1 << 40]
    values = edges + [int(2 ** rng.uniform(0, 40)) for _ in range(2000)]
    assert [fn(v) for v in values] == [bucket_index(v) for v in values]


def test_a_far_target_is_searched_then_limited_then_ok_each_status_with_its_own_errors(paper_robot):
    from pdqik.server.core.tracker import streaming_tracker

    sent = []
    responder = _responder(paper_robot, streaming_tracker(paper_robot, 1_000_000), sent)
    target = Pose((19.8, 0.0, 148.5))  # far from the first guess (0.01 rad everywhere)
    for k in range(1, 3001):
        responder.answer(
            [(encode_target("paper3", k, target, time.monotonic_ns(), "c1"), time.monotonic_ns())]
        )
        if decode_solution(sent[-1]).status == WireStatus.OK:
            break
        time.sleep(0.0005)
    answers = [decode_solution(s) for s in sent]
    order = [a.status for a in answers]
    assert order[-1] == WireStatus.OK and WireStatus.LIMITED in order
    first_limited = order.index(WireStatus.LIMITED)
    assert set(order[:first_limited]) <= {WireStatus.SEARCHING}  # searching, then on its way
    assert set(order[first_limited:-1]) == {WireStatus.LIMITED}
    for a in answers[:-1]:
        gap = math.dist((a.x_mm, a.y_mm, a.z_mm), target.position_mm)
        assert a.position_error_mm == pytest.approx(gap, rel=1e-9, abs=1e-9)  # of what was sent
        assert ("motion limits" if a.status == WireStatus.LIMITED else "searching") in a.message
        assert a.solve_status in (WireStatus.OK, WireStatus.NOT_CONVERGED)
    assert answers[-1].message == "" and answers[-1].position_error_mm < 1e-5
