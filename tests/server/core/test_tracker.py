"""What a robot is sent for a stream of targets (core/tracker.py): every answer judged with the
Eq. 1-3 kinematics and the Python tendon model, not the solver's own code."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pdqik.bench.robust_judge import Mover, errors, residual
from pdqik.common.target_paths import circle
from pdqik.server.core.layout import OUTPUT_OFFSET
from pdqik.server.core.result import SolveStatus
from pdqik.server.core.robot import load_robot
from pdqik.server.core.solver import IkSolver
from pdqik.server.core.tracker import Motion, Tracker, TrackerOptions, streaming_tracker

TICK_S = 0.001
TOL = 1e-6


@pytest.fixture(scope="module")
def robots(robots_dir):
    return {name: load_robot(robots_dir / f"{name}.toml") for name in ("paper3", "uniform4")}


def _settle(tracker, pose, ticks=5000):
    for _ in range(ticks):
        if tracker.answer(pose, TICK_S).code == SolveStatus.OK:
            return
    pytest.fail(f"did not settle on {pose}")


def _centre(robot):
    return np.array([0.0, 0.0, 0.9 * robot.total_length_mm, 1.0, 0.0, 0.0, 0.0])


def test_a_path_is_sent_as_solved_and_ok_at_every_tick(robots):
    robot = robots["paper3"]
    tracker = streaming_tracker(robot, 1_000_000)
    path = circle(robot.total_length_mm, 0.01).poses()
    _settle(tracker, path[0])
    for target in path[1:500]:
        answer = tracker.answer(target, TICK_S)
        assert answer.code == answer.solve_code == SolveStatus.OK and answer.motion == Motion.ARRIVED
        x = np.array(tracker.published)
        assert residual(robot, x, target) <= TOL * (1 + 1e-6)
        assert tuple(answer.row[: len(x)]) == tuple(x)


def test_a_far_jump_is_reached_continuously_within_the_motion_limits(robots):
    robot = robots["paper3"]
    tracker = streaming_tracker(robot, 1_000_000)
    mover = Mover(robot)
    target = circle(robot.total_length_mm, 0.01).poses()[0]
    tracker.reset()  # the straight robot: the circle's first point is a far jump
    prev = np.array(tracker.published)
    cable_speed, bend_speed = robot.motion.max_cable_speed_mm_s, robot.motion.max_bending_speed_rad_s
    cap_s = TrackerOptions().max_dt_s  # one step may spend what holding answers left unused
    motions, cable_sum, bend_sum = [], 0.0, 0.0
    for tick in range(1, 5001):
        answer = tracker.answer(target, TICK_S)
        x = np.array(tracker.published)
        _, cable, bend = mover.move(prev, x)
        assert cable <= cable_speed * cap_s * (1 + 1e-9) and bend <= bend_speed * cap_s * (1 + 1e-9)
        # over the whole run so far: the limits times (its time + the cap), never more
        cable_sum, bend_sum = cable_sum + cable, bend_sum + bend
        assert cable_sum <= cable_speed * (tick * TICK_S + cap_s) * (1 + 1e-9)
        assert bend_sum <= bend_speed * (tick * TICK_S + cap_s) * (1 + 1e-9)
        # the status is of what is sent: OK exactly when it meets the tolerance
        assert (answer.code == SolveStatus.OK) == (residual(robot, x, target) <= TOL * (1 + 1e-6))
        pos_err, _ = errors(robot, x, target)
        row_pos = answer.row[len(x) + OUTPUT_OFFSET["position_error_mm"]]  # of the row sent
        assert row_pos == pytest.approx(pos_err, rel=1e-6, abs=1e-9)
        motions.append(answer.motion)
        prev = x
        if answer.motion == Motion.ARRIVED and answer.code == SolveStatus.OK:
            break
    else:
        pytest.fail("never arrived")
    assert Motion.LIMITED in motions and motions[-1] == Motion.ARRIVED
    assert len(motions) > 100  # a bend of about a radian takes hundreds of ticks at 2 rad/s


def test_an_unreachable_target_held_neither_drifts_nor_searches_again(robots):
    robot = robots["uniform4"]
    tracker = streaming_tracker(robot, 1_000_000)
    path = circle(robot.total_length_mm, 0.01).poses()
    _settle(tracker, path[0])
    down = np.concatenate([path[0][:3], [0.0, 1.0, 0.0, 0.0]])  # tip pointing down: out of reach
    for _ in range(3000):  # search, then travel to the best effort at the limits
        answer = tracker.answer(down, TICK_S)
        if answer.motion == Motion.ARRIVED:
            break
    assert answer.code != SolveStatus.OK and answer.motion == Motion.ARRIVED
    held = np.array(tracker.published)
    for _ in range(100):
        answer = tracker.answer(down, TICK_S)
        assert answer.motion == Motion.ARRIVED
        evaluations = int(answer.row[len(held) + OUTPUT_OFFSET["evaluations"]])
        assert evaluations < 200  # local best effort, no search
    assert np.max(np.abs(np.array(tracker.published) - held)) < 1e-9


def test_after_an_unreachable_episode_the_robot_comes_back_to_the_branch_it_left(robots):
    robot = robots["paper3"]
    tracker = streaming_tracker(robot, 1_000_000)
    mover = Mover(robot)
    path = circle(robot.total_length_mm, 0.01).poses()
    _settle(tracker, path[0])
    for target in path[1:300]:
        tracker.answer(target, TICK_S)
    before = np.array(tracker.published)
    here = path[299]
    far = np.concatenate([1.3 * robot.total_length_mm * here[:3] / np.linalg.norm(here[:3]), [1, 0, 0, 0]])
    for _ in range(100):
        tracker.answer(far, TICK_S)
    for _ in range(3000):
        answer = tracker.answer(here, TICK_S)
        if answer.code == SolveStatus.OK:
            break
    assert answer.code == SolveStatus.OK
    travel = np.max(np.abs(mover.cables_mm(np.array(tracker.published)) - mover.cables_mm(before)))
    assert travel < 0.05  # the same branch (a flip is millimetres of cable)


@pytest.mark.parametrize("direction_deg", range(0, 360, 45))
def test_leaving_the_phi_free_centre_of_a_redundant_robot_stays_ok(robots, direction_deg):
    robot = robots["uniform4"]
    tracker = streaming_tracker(robot, 1_000_000)
    centre = _centre(robot)
    _settle(tracker, centre)
    a = math.radians(direction_deg)
    for k in range(1, 200):
        target = centre.copy()
        target[:2] += 0.01 * k * np.array([math.cos(a), math.sin(a)])
        answer = tracker.answer(target, TICK_S)
        assert answer.code == SolveStatus.OK, (k, answer)


def test_a_malformed_target_is_answered_with_its_code_and_moves_nothing(robots):
    robot = robots["paper3"]
    tracker = Tracker(IkSolver(robot))
    before = tracker.published
    answer = tracker.answer([0.0, 0.0, 100.0, math.nan, 0.0, 0.0, 0.0], TICK_S)
    assert answer.code == SolveStatus.INVALID_NUMBER and tracker.published == before


def _published_after(robot, pose, gaps_s):
    """What was sent after each of the answers at the given gaps, from the same settled start."""
    tracker = streaming_tracker(robot, 1_000_000)
    _settle(tracker, circle(robot.total_length_mm, 0.01).poses()[0])
    sent = [np.array(tracker.published)]
    for dt in gaps_s:
        motion = tracker.answer(pose, dt).motion
        sent.append(np.array(tracker.published))
    assert motion == Motion.LIMITED  # still on its way: every answer moved as far as it could
    return sent


def test_jittered_answers_keep_the_full_speed_and_a_long_pause_grants_no_jump(robots):
    robot = robots["paper3"]
    mover = Mover(robot)
    far = circle(robot.total_length_mm, 0.01).poses()[0] + [10.0, 0, 0, 0, 0, 0, 0]  # 10 mm across

    def travel(a, b):
        return mover.move(a, b)[1]  # largest cable change, mm

    steady = _published_after(robot, far, [None] + [TICK_S] * 40)
    jittered = _published_after(robot, far, [None] + [1.6e-3, 0.4e-3] * 20)  # the same 40 ms
    assert travel(jittered[0], jittered[-1]) == pytest.approx(travel(steady[0], steady[-1]), rel=1e-6)
    # a 100 Hz stream moves the robot as fast: its last two answers (20 ms) as far as 20 at 1 kHz
    slow = _published_after(robot, far, [None] + [10 * TICK_S] * 6)
    assert travel(slow[-3], slow[-1]) == pytest.approx(travel(steady[-21], steady[-1]), rel=1e-6)
    # a 10 s pause before an answer grants max_dt_s of motion, not 10 s of it
    paused = _published_after(robot, far, [None] + [10.0] + [TICK_S] * 39)
    cable_speed = robot.motion.max_cable_speed_mm_s
    extra = travel(paused[0], paused[-1]) - travel(steady[0], steady[-1])
    assert extra <= cable_speed * TrackerOptions().max_dt_s * (1 + 1e-9)


def test_without_limits_the_goal_is_sent_as_soon_as_it_is_chosen(robots):
    robot = robots["paper3"]
    tracker = Tracker(IkSolver(robot), limited=False)
    target = circle(robot.total_length_mm, 0.01).poses()[0]
    motions = [tracker.answer(target, TICK_S).motion for _ in range(5)]
    # a jump: a few answers comparing branches (SEARCHING, holding), then the nearest one, at once
    assert Motion.LIMITED not in motions and motions[-1] == Motion.ARRIVED
    assert motions.index(Motion.ARRIVED) <= 1 + TrackerOptions().branch_starts // 2
    assert residual(robot, np.array(tracker.published), target) <= TOL * (1 + 1e-6)


def test_bad_tracker_options_are_named_errors():
    from pdqik.server.core.errors import SolverOptionsError

    with pytest.raises(
        SolverOptionsError, match=r"search_starts_per_answer = -1, allowed an integer in \[0, 1000\]"
    ):
        TrackerOptions(search_starts_per_answer=-1)
    with pytest.raises(SolverOptionsError, match=r"research_distance_mm = 0.0, allowed a finite number > 0"):
        TrackerOptions(research_distance_mm=0.0)


def test_the_solve_and_search_budgets_grow_with_the_deadline_from_a_floor():
    from pdqik.server.core.tracker import MIN_EVALUATIONS, streaming_budgets

    short, long = streaming_budgets(3, 100_000), streaming_budgets(3, 10_000_000)
    assert all(MIN_EVALUATIONS <= a <= b for a, b in zip(short, long, strict=True))
    assert long[0] > 10 * MIN_EVALUATIONS  # a 10 ms deadline holds far more than the floor
    assert streaming_budgets(12, 1_000_000) < streaming_budgets(3, 1_000_000)


def test_the_budgets_are_counts_fixed_by_the_robot_and_the_deadline_not_by_the_machine(robots):
    from pdqik.server.core.tracker import (
        REFERENCE_EVALUATION_NS_PER_SECTION,
        SEARCH_SHARE_OF_DEADLINE,
        SOLVE_SHARE_OF_DEADLINE,
        streaming_budgets,
    )

    cost = 3 * REFERENCE_EVALUATION_NS_PER_SECTION
    want = (int(SOLVE_SHARE_OF_DEADLINE * 1e6 / cost), int(SEARCH_SHARE_OF_DEADLINE * 1e6 / cost))
    assert streaming_budgets(3, 1_000_000) == want
    tracker = streaming_tracker(robots["paper3"], 1_000_000)
    assert tracker.solver.options.max_evaluations == want[0]
    assert tracker.options.search_evaluations_per_answer == want[1]


def _random_stream(robot, rng: np.random.Generator, count: int):
    """(target, dt_s) pairs of a seeded stream: mostly path steps, with jumps, held targets,
    unreachable ones (beyond the length, or the tip turned down), a malformed one now and then,
    and gaps from jitter to a long pause."""
    from pdqik.bench.robust_judge import tip_pose
    from pdqik.server.core.search import random_configuration

    def reachable():
        return tip_pose(robot, random_configuration(robot, rng, 0.7))

    target = reachable()
    gaps = (None, TICK_S, 0.4e-3, 1.6e-3, 0.01, 2.0)
    for _ in range(count):
        kind = rng.random()
        if kind < 0.08:
            target = reachable()  # a jump
        elif kind < 0.12:
            target = np.concatenate(
                [1.3 * robot.total_length_mm * target[:3] / np.linalg.norm(target[:3]), [1, 0, 0, 0]]
            )
        elif kind < 0.15:
            target = np.concatenate([target[:3], [0.0, 1.0, 0.0, 0.0]])  # the tip turned down
        elif kind < 0.17:
            yield np.array([0.0, 0.0, math.nan, 1.0, 0.0, 0.0, 0.0]), TICK_S
            continue
        elif kind < 0.95:
            target = target.copy()
            target[:3] += rng.normal(0.0, 0.02, 3)  # a path step
        yield target, gaps[int(rng.integers(len(gaps)))] if rng.random() < 0.2 else TICK_S


@pytest.mark.parametrize("name, seed", [("paper3", 1), ("paper3", 2), ("uniform4", 3)])
def test_the_compiled_answer_equals_the_python_reference_on_seeded_random_streams(robots, name, seed):
    from reference_tracker import ReferenceTracker

    from pdqik.server.core.solver import SolverOptions
    from pdqik.server.core.tracker import streaming_budgets

    robot = robots[name]
    solve, search = streaming_budgets(robot.n_sections, 1_000_000)
    tracker = streaming_tracker(robot, 1_000_000)
    reference = ReferenceTracker(
        IkSolver(robot, SolverOptions(max_evaluations=solve)),
        TrackerOptions(search_evaluations_per_answer=search),
    )
    nx, motions = 2 * robot.n_sections, set()
    upto = nx + OUTPUT_OFFSET["source"] + 1  # the row as a solve writes it (not the Tracker's fields)
    for k, (target, dt) in enumerate(_random_stream(robot, np.random.default_rng(seed), 400)):
        answer = tracker.answer(target, dt)
        code, solve_code, motion, row = reference.answer(target, dt)
        assert (answer.code, answer.solve_code, answer.motion) == (code, solve_code, motion), k
        assert tuple(answer.row)[:upto] == row[:upto], k  # bit for bit
        assert tracker.published == reference.published, k
        motions.add(motion)
    assert motions == {Motion.ARRIVED, Motion.LIMITED, Motion.SEARCHING}  # every path was taken
