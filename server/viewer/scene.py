"""The viewer's scene: entity paths, section colours, the static data and the blueprint.

Entity tree (per robot, ``/robots/<robot_id>/``):

    backbone            LineStrips3D, one strip per section (colour SECTION_COLORS[i])
    section_frames      Arrows3D, x/y/z axes (red/green/blue) of every section's distal end
    target, tip         Transform3D + TransformAxes3D: target pose and achieved tip pose
    tip_trail           LineStrips3D of the last trail_frames achieved tip positions
    cables_mm           Scalars, one series per cable (s<section>c<cable>)
    timing/solve_us, timing/receive_to_publish_us           Scalars, us
    error/tip_mm, error/orientation_rad                     Scalars
    health/status, health/deadline_misses                   Scalars (WireStatus code; running count)
    events              TextLog: status changes
    geometry            TextDocument (static): the sections, limits and cables

plus ``/viewer/events`` (TextLog: frames the ring dropped). Timelines: ``answer`` (the server's
answer sequence: each frame its own value; the one the time panel shows), ``tick`` (server tick
sequence; answers polled between two ticks share one) and ``server_time`` (server monotonic
clock, as a duration). Coordinates: right handed, Z up, mm.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from pdqik.server.core.robot import RobotModel

ANSWER_TIMELINE = "answer"
TICK_TIMELINE = "tick"
TIME_TIMELINE = "server_time"
VIEWER_EVENTS = "/viewer/events"
# Saturated colours, none of them grey or the viewer's UI blue, so that a screenshot can find them.
SECTION_COLORS = np.array(
    [
        (230, 25, 75),
        (60, 180, 75),
        (255, 225, 25),
        (0, 130, 200),
        (245, 130, 48),
        (145, 30, 180),
        (70, 240, 240),
        (240, 50, 230),
        (210, 245, 60),
        (250, 190, 212),
        (0, 128, 128),
        (170, 110, 40),
    ],
    dtype=np.uint8,
)
AXIS_COLORS = np.array([(255, 0, 0), (0, 255, 0), (0, 0, 255)], dtype=np.uint8)
TRAIL_COLOR = (200, 200, 200)
BACKBONE_RADIUS_UI = -3.0  # negative radii are UI points: thick at any zoom
SERIES = (
    ("timing/solve_us", "solve_us", "solve (us)"),
    ("timing/receive_to_publish_us", "receive_to_publish_us", "receive to publish (us)"),
    ("error/tip_mm", "tip_error_mm", "tip error (mm)"),
    ("error/orientation_rad", "orientation_error_rad", "orientation error (rad)"),
    ("health/status", "status", "status code"),
)
MISSES_PATH = "health/deadline_misses"


def robot_path(robot: RobotModel) -> str:
    """The entity path of a robot's subtree."""
    return f"/robots/{robot.robot_id}"


def section_colors(n_sections: int) -> np.ndarray:
    """(n, 3) uint8 colour of every section, base first."""
    return SECTION_COLORS[np.arange(n_sections) % len(SECTION_COLORS)]


def axis_length_mm(robot: RobotModel) -> float:
    """Length of the drawn pose axes, mm: a tenth of the robot."""
    return 0.1 * robot.total_length_mm


def cable_names(robot: RobotModel) -> list[str]:
    """Series name of every cable, section by section: s1c1, s1c2, ..."""
    return [f"s{i + 1}c{j + 1}" for i, s in enumerate(robot.sections) for j in range(s.tendons.count)]


def geometry_markdown(robot: RobotModel) -> str:
    """The robot's sections as a Markdown table."""
    rows = [
        f"# {robot.name} (`{robot.robot_id}`)",
        "",
        "| section | length (mm) | bending limit (deg) | cables | cable radius (mm) |",
        "|---|---|---|---|---|",
    ]
    for i, s in enumerate(robot.sections):
        rows.append(
            f"| {i + 1} | {s.length_mm:g} | {math.degrees(s.max_bending_rad):g} | "
            f"{s.tendons.count} | {s.tendons.radius_mm:g} |"
        )
    return "\n".join(rows)


def log_static(rec: rr.RecordingStream, robots: Sequence[RobotModel]) -> None:
    """Logs everything that does not change: coordinates, placement, colours, names, geometry."""
    rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    spacing = 0.8 * max(r.total_length_mm for r in robots)
    for k, robot in enumerate(robots):
        p, n = robot_path(robot), robot.n_sections
        # Robots side by side along Y so that several do not overlap; one robot sits at 0.
        rec.log(p, rr.Transform3D(translation=(0.0, k * spacing, 0.0)), static=True)
        rec.log(
            f"{p}/backbone",
            rr.LineStrips3D.from_fields(
                colors=section_colors(n),
                radii=np.full(n, BACKBONE_RADIUS_UI, dtype=np.float32),
                labels=[f"section {i + 1}" for i in range(n)],
                show_labels=False,
            ),
            static=True,
        )
        rec.log(
            f"{p}/section_frames", rr.Arrows3D.from_fields(colors=np.tile(AXIS_COLORS, (n, 1))), static=True
        )
        for name in ("target", "tip"):
            rec.log(f"{p}/{name}", rr.TransformAxes3D(axis_length_mm(robot)), static=True)
        rec.log(
            f"{p}/tip_trail", rr.LineStrips3D.from_fields(colors=[TRAIL_COLOR], radii=[-1.0]), static=True
        )
        if sum(s.tendons.count for s in robot.sections):
            rec.log(f"{p}/cables_mm", rr.SeriesLines(names=cable_names(robot)), static=True)
        for path, _field, label in SERIES:
            rec.log(f"{p}/{path}", rr.SeriesLines(names=f"{robot.robot_id} {label}"), static=True)
        rec.log(f"{p}/{MISSES_PATH}", rr.SeriesLines(names=f"{robot.robot_id} deadline misses"), static=True)
        rec.log(
            f"{p}/geometry",
            rr.TextDocument(geometry_markdown(robot), media_type=rr.MediaType.MARKDOWN),
            static=True,
        )


def _eye(robots: Sequence[RobotModel]) -> rrb.EyeControls3D:
    """A camera that sees every robot whole at any bend: ~1.8 lengths off, looking at mid-height."""
    reach = max(r.total_length_mm for r in robots)
    middle_y = 0.4 * reach * (len(robots) - 1)  # robots stand 0.8 reach apart along Y
    return rrb.EyeControls3D(
        position=(1.2 * reach, middle_y - 1.2 * reach, 0.8 * reach),
        look_target=(0.0, middle_y, 0.4 * reach),
        eye_up=(0.0, 0.0, 1.0),
    )


def blueprint(robots: Sequence[RobotModel]) -> rrb.Blueprint:
    """A 3D view of the robots beside time-series panels and the event log."""
    paths = [robot_path(r) for r in robots]

    def series(name: str, *subpaths: str) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(
            name=name, origin="/", contents=[f"+ {p}/{s}" for p in paths for s in subpaths]
        )

    side = rrb.Vertical(
        series("Timing (us)", "timing/**"),
        series("Tip error (mm)", "error/tip_mm"),
        series("Orientation error (rad)", "error/orientation_rad"),
        series("Cable displacement (mm)", "cables_mm"),
        series("Status code and deadline misses", "health/**"),
        rrb.Tabs(
            rrb.TextLogView(
                name="Events", origin="/", contents=[*(f"+ {p}/events" for p in paths), f"+ {VIEWER_EVENTS}"]
            ),
            *(
                rrb.TextDocumentView(name=f"{r.robot_id} geometry", origin=f"{robot_path(r)}/geometry")
                for r in robots
            ),
        ),
    )
    view3d = rrb.Spatial3DView(
        name="Robots",
        origin="/",
        contents=[*(f"+ {p}/**" for p in paths), *(f"- {p}/geometry" for p in paths)],
        eye_controls=_eye(robots),
    )
    return rrb.Blueprint(
        rrb.Horizontal(view3d, side, column_shares=[3, 2]),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed", timeline=ANSWER_TIMELINE),
    )
