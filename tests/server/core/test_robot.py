"""Robot files: the shipped ones load, bad ones are rejected with named errors."""

from __future__ import annotations

import math

import pytest

from pdqik.server.core.errors import RobotFileError
from pdqik.server.core.robot import load_robot, robot_from_dict, uniform_robot

SHIPPED = {"paper3": 3, "uniform4": 4, "uniform5": 5, "uniform6": 6, "uniform12": 12, "unequal4": 4}


def _section(**over):
    s = {
        "length_mm": 55.0,
        "max_bending_deg": 100.0,
        "tendons": {"count": 3, "radius_mm": 5.0, "offset_deg": 0.0},
    }
    s.update(over)
    return s


@pytest.mark.parametrize("name,n", sorted(SHIPPED.items()))
def test_every_shipped_robot_file_loads_with_its_section_count(robots_dir, name, n):
    robot = load_robot(robots_dir / f"{name}.toml")
    assert robot.robot_id == name
    assert robot.n_sections == n


def test_paper_robot_is_three_sections_of_55_mm_bending_100_deg(paper_robot):
    assert paper_robot.lengths_mm() == (55.0, 55.0, 55.0)
    assert paper_robot.total_length_mm == 165.0
    assert all(math.isclose(v, math.radians(100.0)) for v in paper_robot.max_bending_rad())


def test_unequal_robot_has_sections_of_different_lengths(robots_dir):
    robot = load_robot(robots_dir / "unequal4.toml")
    assert len(set(robot.lengths_mm())) == 4


def test_cable_angles_are_spaced_evenly_from_the_offset():
    robot = robot_from_dict(
        {"id": "r", "sections": [_section(tendons={"count": 4, "radius_mm": 2.0, "offset_deg": 90.0})]}
    )
    angles = robot.sections[0].tendons.cable_angles_rad()
    assert angles == pytest.approx([math.pi / 2, math.pi, 3 * math.pi / 2, 2 * math.pi])


def test_uniform_robot_matches_the_paper_file(paper_robot):
    built = uniform_robot(3)
    assert built.lengths_mm() == paper_robot.lengths_mm()
    assert built.max_bending_rad() == paper_robot.max_bending_rad()
    assert built.geometry_key() == paper_robot.geometry_key()


def test_geometry_key_changes_with_a_length():
    a = uniform_robot(3, length_mm=55.0)
    b = uniform_robot(3, length_mm=56.0)
    assert a.geometry_key() != b.geometry_key()


@pytest.mark.parametrize(
    "data,match",
    [
        ({"id": "r", "sections": []}, r"'sections' must list 1\.\.32"),
        ({"id": "r"}, r"'sections' must list"),
        (
            {"id": "r", "sections": [_section(length_mm=0.0)]},
            r"sections\[0\]\.length_mm = 0\.0 is outside .*\(0, inf\]",
        ),
        ({"id": "r", "sections": [_section(length_mm=-5)]}, r"length_mm = -5 is outside"),
        ({"id": "r", "sections": [_section(length_mm="long")]}, r"length_mm = 'long', expected a number"),
        (
            {"id": "r", "sections": [_section(max_bending_deg=0.0)]},
            r"max_bending_deg = 0\.0 is outside .*\(0, 180\]",
        ),
        ({"id": "r", "sections": [_section(max_bending_deg=190.0)]}, r"max_bending_deg = 190\.0 is outside"),
        ({"id": "r", "sections": [_section(max_bending_deg=float("nan"))]}, r"expected a finite number"),
        ({"id": "r", "sections": [_section(tendons=None)]}, r"tendons must be a table"),
        (
            {"id": "r", "sections": [_section(tendons={"count": 0, "radius_mm": 1.0, "offset_deg": 0.0})]},
            r"tendons\.count = 0, allowed an integer in \[1, 16\]",
        ),
        (
            {"id": "r", "sections": [_section(tendons={"count": 3, "radius_mm": -1.0, "offset_deg": 0.0})]},
            r"radius_mm = -1\.0 is outside",
        ),
        (
            {"id": "r", "sections": [_section(tendons={"count": 3, "radius_mm": 1.0, "offset_deg": 400.0})]},
            r"offset_deg = 400\.0 is outside the allowed range \[-360, 360\]",
        ),
        ({"id": "bad/id", "sections": [_section()]}, r"field 'id' must be a non-empty string"),
        ({"sections": [_section()]}, r"field 'id'"),
        ({"id": "r", "sections": [_section()] * 33}, r"33 sections, allowed 1\.\.32"),
    ],
)
def test_bad_robot_descriptions_are_rejected_naming_field_value_and_range(data, match):
    with pytest.raises(RobotFileError, match=match):
        robot_from_dict(data)


def test_missing_robot_file_is_a_named_error(tmp_path):
    with pytest.raises(RobotFileError, match=r"cannot read robot file .*nope\.toml"):
        load_robot(tmp_path / "nope.toml")


def test_robot_file_that_is_not_toml_is_a_named_error(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("id = [unclosed\n")
    with pytest.raises(RobotFileError, match=r"is not valid TOML"):
        load_robot(path)


def test_robot_file_with_zero_sections_is_rejected(tmp_path):
    path = tmp_path / "empty.toml"
    path.write_text('id = "empty"\nsections = []\n')
    with pytest.raises(RobotFileError, match=r"empty\.toml: field 'sections'"):
        load_robot(path)


def test_motion_limits_come_from_the_motion_table_or_the_safe_defaults(robots_dir):
    from pdqik.server.core.robot import DEFAULT_MAX_BENDING_SPEED_RAD_S, DEFAULT_MAX_CABLE_SPEED_MM_S

    plain = robot_from_dict({"id": "r", "sections": [_section()]})
    assert (plain.motion.max_cable_speed_mm_s, plain.motion.max_bending_speed_rad_s) == (
        DEFAULT_MAX_CABLE_SPEED_MM_S,
        DEFAULT_MAX_BENDING_SPEED_RAD_S,
    )
    fast = robot_from_dict(
        {
            "id": "r",
            "sections": [_section()],
            "motion": {"max_cable_speed_mm_s": 55.5, "max_bending_speed_rad_s": 4},
        }
    )
    assert (fast.motion.max_cable_speed_mm_s, fast.motion.max_bending_speed_rad_s) == (55.5, 4.0)
    for name in ("paper3", "uniform4", "uniform5", "uniform6", "uniform12", "unequal4"):
        assert load_robot(robots_dir / f"{name}.toml").motion.max_cable_speed_mm_s > 0


@pytest.mark.parametrize(
    "motion, match",
    [
        (
            {"max_cable_speed_mm_s": 0.0},
            r"motion\.max_cable_speed_mm_s = 0\.0 is outside the allowed range \(0, 10000\]",
        ),
        (
            {"max_bending_speed_rad_s": -1},
            r"motion\.max_bending_speed_rad_s = -1 is outside the allowed range",
        ),
        ({"max_cable_speed_mm_s": "fast"}, r"expected a number in \(0, 10000\]"),
        ({"max_speed": 3.0}, r"\[motion\] has unknown field\(s\) \['max_speed'\]"),
        ("slow", r"\[motion\] must be a table"),
    ],
)
def test_bad_motion_limits_are_rejected_naming_field_value_and_range(motion, match):
    with pytest.raises(RobotFileError, match=match):
        robot_from_dict({"id": "r", "sections": [_section()], "motion": motion})
