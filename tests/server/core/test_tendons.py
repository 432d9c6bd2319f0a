"""Cable displacements against hand-computed cases (positive = pulled)."""

from __future__ import annotations

import math

import pytest

from pdqik.server.core.robot import robot_from_dict
from pdqik.server.core.tendons import cable_displacements_mm


def _robot(*sections):
    return robot_from_dict(
        {
            "id": "t",
            "sections": [
                {
                    "length_mm": 50.0,
                    "max_bending_deg": 120.0,
                    "tendons": {"count": c, "radius_mm": r, "offset_deg": o},
                }
                for c, r, o in sections
            ],
        }
    )


def test_straight_robot_moves_no_cable():
    robot = _robot((3, 5.0, 0.0), (3, 4.0, 60.0))
    assert cable_displacements_mm(robot, [0.0] * 4) == ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def test_bending_towards_cable_0_pulls_it_and_pays_out_the_others():
    robot = _robot((3, 5.0, 0.0))
    # theta = 0.5 rad towards phi = 0: cable 0 (sigma = 0) shortens by r theta = 2.5 mm;
    # cables at 120 and 240 deg lengthen by r theta cos(120 deg) = -1.25 mm each.
    ((c0, c1, c2),) = cable_displacements_mm(robot, [0.5, 0.0])
    assert (c0, c1, c2) == pytest.approx((2.5, -1.25, -1.25), abs=1e-12)


def test_equally_spaced_cables_sum_to_zero():
    robot = _robot((4, 3.0, 10.0))
    (row,) = cable_displacements_mm(robot, [1.1, 2.3])
    assert sum(row) == pytest.approx(0.0, abs=1e-12)


def test_cables_of_section_two_run_through_section_one():
    robot = _robot((2, 5.0, 0.0), (2, 4.0, 90.0))
    # section 2's cable 0 sits at 90 deg: bending section 1 by 0.4 towards 90 deg pulls it by
    # 4 * 0.4; section 2 bending by 0.2 towards 0 deg adds 4 * 0.2 * cos(-90 deg) = 0.
    rows = cable_displacements_mm(robot, [0.4, math.pi / 2, 0.2, 0.0])
    assert rows[1][0] == pytest.approx(1.6, abs=1e-12)
    assert rows[1][1] == pytest.approx(-1.6, abs=1e-12)
    assert rows[0][0] == pytest.approx(0.0, abs=1e-12)  # section 1's cable at 0 deg: cos(90 deg)


def test_negative_theta_is_the_same_bend_as_positive_theta_half_a_turn_away():
    robot = _robot((3, 5.0, 0.0))
    a = cable_displacements_mm(robot, [0.7, 0.3])
    b = cable_displacements_mm(robot, [-0.7, 0.3 + math.pi])
    assert a[0] == pytest.approx(b[0], abs=1e-12)


def test_the_matrix_form_is_the_sum_over_the_sections_below_on_seeded_random_configurations(robots_dir):
    import random

    from pdqik.server.core.robot import load_robot
    from pdqik.server.core.tendons import Cables

    rng = random.Random(11)
    for name in ("paper3", "unequal4"):
        robot = load_robot(robots_dir / f"{name}.toml")
        model = Cables(robot)
        for _ in range(100):
            x = [
                rng.uniform(-1.7, 1.7) if i % 2 == 0 else rng.uniform(-math.pi, math.pi)
                for i in range(2 * robot.n_sections)
            ]
            for i, (section, row) in enumerate(zip(robot.sections, model.displacements_mm(x), strict=True)):
                r = section.tendons.radius_mm
                want = [
                    r * sum(x[2 * k] * math.cos(x[2 * k + 1] - sigma) for k in range(i + 1))
                    for sigma in section.tendons.cable_angles_rad()
                ]
                assert row == pytest.approx(want, abs=1e-12)
