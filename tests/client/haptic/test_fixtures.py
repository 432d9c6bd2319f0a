"""Virtual fixtures: the wall at the reach boundary, the drag while LIMITED and near a limit."""

from __future__ import annotations

import pytest

from pdqik.client.haptic.fixtures import BoundaryWall, FixtureSettings, Resistance, at_boundary
from pdqik.client.solution import Solution
from pdqik.proto.status import WireStatus


def _answer(
    status: WireStatus,
    tip: tuple[float, float, float],
    solve: WireStatus | None = None,
    bending_margin_rad: float = 1.0,
    reach_margin_mm: float = 10.0,
) -> Solution:
    return Solution(
        sequence=1,
        status=status,
        solve_status=solve or status,
        theta_rad=(),
        phi_rad=(),
        cable_displacement_mm=(),
        tip_position_mm=tip,
        tip_orientation_wxyz=(1.0, 0.0, 0.0, 0.0),
        position_error_mm=0.0,
        orientation_error_rad=0.0,
        iterations=1,
        solve_time_us=10.0,
        superseded_sequences=(),
        message="",
        round_trip=None,
        bending_margin_rad=bending_margin_rad,
        reach_margin_mm=reach_margin_mm,
    )


def test_a_best_effort_places_a_wall_through_the_reached_tip_normal_to_the_gap():
    wall = BoundaryWall(FixtureSettings(wall_stiffness_n_per_mm=0.5))
    wall.learn(_answer(WireStatus.UNREACHABLE, (63.8, 0.0, 148.5)), (70.0, 0.0, 148.5))
    assert wall.point_mm == (63.8, 0.0, 148.5) and wall.normal == pytest.approx((1.0, 0.0, 0.0))
    # rendered against the current command, not the answer's
    assert wall.penetration_mm((66.8, 5.0, 148.5)) == pytest.approx(3.0)
    assert wall.force_n((66.8, 5.0, 148.5)) == pytest.approx((-1.5, 0.0, 0.0))
    assert wall.force_n((60.0, 0.0, 148.5)) == (0.0, 0.0, 0.0)  # the free side


def test_an_ok_answer_beyond_the_wall_removes_it_and_one_on_the_free_side_does_not():
    wall = BoundaryWall(FixtureSettings())
    wall.learn(_answer(WireStatus.NOT_CONVERGED, (63.8, 0.0, 148.5)), (66.0, 0.0, 148.5))
    wall.learn(_answer(WireStatus.OK, (40.0, 0.0, 148.5)), (40.0, 0.0, 148.5))
    assert wall.point_mm is not None
    wall.learn(_answer(WireStatus.OK, (65.0, 0.0, 148.5)), (65.0, 0.0, 148.5))
    assert wall.point_mm is None and wall.clears == 1


def test_a_late_answer_renders_as_its_solve_status_but_never_moves_the_wall():
    late = _answer(WireStatus.DEADLINE_MISSED, (63.8, 0.0, 148.5), solve=WireStatus.UNREACHABLE)
    assert at_boundary(late)
    wall = BoundaryWall(FixtureSettings())
    wall.learn(late, (70.0, 0.0, 148.5))
    assert wall.point_mm is None


def test_a_best_effort_at_its_target_makes_no_wall():
    wall = BoundaryWall(FixtureSettings(wall_min_gap_mm=0.05))
    wall.learn(_answer(WireStatus.AT_BOUND, (10.0, 0.0, 150.0)), (10.01, 0.0, 150.0))
    assert wall.point_mm is None


def test_the_drag_acts_while_limited_and_grows_near_a_limit():
    s = FixtureSettings(limited_damping_n_s_per_mm=0.002, margin_damping_n_s_per_mm=0.004)
    drag = Resistance(s)
    velocity = (100.0, 0.0, 0.0)  # mm/s
    assert drag.force_n(_answer(WireStatus.OK, (0.0, 0.0, 150.0)), velocity) == (0.0, 0.0, 0.0)
    assert drag.force_n(_answer(WireStatus.LIMITED, (0.0, 0.0, 150.0)), velocity) == pytest.approx(
        (-0.2, 0.0, 0.0)
    )
    half = _answer(WireStatus.OK, (0.0, 0.0, 150.0), bending_margin_rad=s.margin_zone_rad / 2)
    assert drag.force_n(half, velocity) == pytest.approx((-0.2, 0.0, 0.0))
    straight = _answer(WireStatus.OK, (0.0, 0.0, 165.0), reach_margin_mm=0.0)
    assert drag.force_n(straight, velocity) == pytest.approx((-0.4, 0.0, 0.0))
