"""Target paths of the paper's evaluation (Wild et al., Section III, Figs. 2-3).

Tip poses for a continuum robot of total length ``L`` (mm), base at the
origin, straight along +Z. The four primitive paths lie in the X-Y plane at
``z = 0.9 L`` with the tip held along Z0 (identity quaternion). The complex
path spirals down from the straight tip ``(0, 0, L)`` into a square, with
the tip z axis aimed at a fixed point.

Points are spaced uniformly along arc length. A path of arc length ``S``
is cut into ``N = round(S / step_mm)`` equal pieces, so the actual spacing
is ``S / N``; it differs from ``step_mm`` by at most ``step_mm / (2 N)``
relative, and the path ends exactly on its analytic end point (closed
paths repeat their first point as their last). Chords are slightly shorter
than the arc step where the curvature radius nears the step (e.g. the spiral
centre at a 1 mm step); at 0.01 mm all paths are uniform to < 0.01 %.
The sampling itself is ``pdqik.common.polyline``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pdqik.common.errors import PathError
from pdqik.common.polyline import (
    check_step,
    positive_finite,
    sample_curve,
    segment_count,
    straight_polyline,
)

PRIMITIVE_PATH_NAMES = ("circle", "square", "spiral", "dual_loop")
ALL_PATH_NAMES = (*PRIMITIVE_PATH_NAMES, "complex")

HEIGHT_FRACTION = 0.9  # paths lie at 90 % of the robot length
CIRCLE_RADIUS_FRACTION = 0.12  # circle radius, fraction of L
SPIRAL_PITCH_FRACTION = 0.05  # distance between spiral loops, fraction of L
# Complex square side as a fraction of L. The 3 x 55 mm robot with
# theta <= 100 deg reaches at most r = 0.413 L (68.15 mm) at z = 0.9 L with the
# tip orientation free (multi-start IPOPT on the PCC model; 0.387 L = 63.8 mm with
# the tip along Z0); a side of 0.473 L puts the square's corners at 81 % of the
# orientation-free radius, the paper's "81 % of the workspace boundary".
COMPLEX_SIDE_FRACTION = 0.473


@dataclass(frozen=True)
class TargetPath:
    """A sampled target path of tip poses.

    Attributes:
        name: One of ``ALL_PATH_NAMES``.
        positions_mm: (P, 3) tip positions in the base frame, mm.
        orientations_wxyz: (P, 4) unit tip quaternions, scalar first.
        step_mm: Requested arc-length spacing between points, mm.
        description: The geometric choices made for this path.
    """

    name: str
    positions_mm: np.ndarray
    orientations_wxyz: np.ndarray
    step_mm: float
    description: str

    def __post_init__(self) -> None:
        pos = np.ascontiguousarray(self.positions_mm, dtype=np.float64)
        quat = np.ascontiguousarray(self.orientations_wxyz, dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] != 3 or quat.shape != (pos.shape[0], 4):
            raise PathError(
                f"positions_mm must be (P, 3) and orientations_wxyz (P, 4); got "
                f"{pos.shape} and {quat.shape}. Pass one quaternion per position."
            )
        # Frozen dataclass: freeze the arrays too, so no consumer alters a shared path.
        pos.flags.writeable = quat.flags.writeable = False
        object.__setattr__(self, "positions_mm", pos)
        object.__setattr__(self, "orientations_wxyz", quat)

    def __len__(self) -> int:
        return int(self.positions_mm.shape[0])

    def poses(self) -> np.ndarray:
        """Return the (P, 7) array ``x, y, z, w, qx, qy, qz`` (mm, unit quaternion)."""
        return np.ascontiguousarray(np.hstack([self.positions_mm, self.orientations_wxyz]))


# --------------------------------------------------------------------------- checks
def _check_length(length_mm: object) -> float:
    return positive_finite("total_length_mm", length_mm, "Pass the robot length in mm, e.g. 165.")


# --------------------------------------------------------------------------- shapes
def _square_vertices(half_mm: float, z_mm: float) -> np.ndarray:
    """Square centred on Z, starting at the +X edge midpoint, counter-clockwise."""
    h = half_mm
    return np.array(
        [[h, 0, z_mm], [h, h, z_mm], [-h, h, z_mm], [-h, -h, z_mm], [h, -h, z_mm], [h, 0, z_mm]],
        dtype=np.float64,
    )


def _identity(count: int) -> np.ndarray:
    return np.tile(np.array([1.0, 0.0, 0.0, 0.0]), (count, 1))


def _planar(name: str, xyz: np.ndarray, step: float, description: str) -> TargetPath:
    return TargetPath(name, xyz, _identity(xyz.shape[0]), step, description)


# --------------------------------------------------------------------------- primitives
def circle(total_length_mm: float, step_mm: float = 0.01) -> TargetPath:
    """Circle of radius 0.12 L at z = 0.9 L, from (R, 0) counter-clockwise, closed.

    Args:
        total_length_mm: Robot length L, mm.
        step_mm: Arc-length spacing, mm.
    """
    length, step = _check_length(total_length_mm), check_step(step_mm)
    radius = CIRCLE_RADIUS_FRACTION * length
    count = segment_count(2.0 * math.pi * radius, step)
    # Equal angles are equal arc lengths on a circle: sample analytically.
    angle = 2.0 * math.pi * np.arange(count + 1) / count
    xyz = np.column_stack(
        [radius * np.cos(angle), radius * np.sin(angle), np.full(count + 1, HEIGHT_FRACTION * length)]
    )
    xyz[-1] = xyz[0]
    return _planar(
        "circle",
        xyz,
        step,
        f"Circle, radius {radius:.6g} mm (12% of L) centred on Z at z = 0.9 L, "
        "starting at (R, 0) and running counter-clockwise; closed.",
    )


def square(total_length_mm: float, step_mm: float = 0.01, side_mm: float = 60.0) -> TargetPath:
    """Square of side ``side_mm`` at z = 0.9 L, centred on Z, closed.

    Starts at the midpoint of the +X edge, (side/2, 0), and runs counter-
    clockwise, matching the circle's start on the +X axis. Corners are samples.

    Args:
        total_length_mm: Robot length L, mm.
        step_mm: Arc-length spacing, mm.
        side_mm: Side length, mm (the paper uses 60 mm for every L).
    """
    length, step = _check_length(total_length_mm), check_step(step_mm)
    side = positive_finite("side_mm", side_mm, "Pass the square's side in mm, e.g. 60.0.")
    xyz = straight_polyline(_square_vertices(side / 2.0, HEIGHT_FRACTION * length), step)
    return _planar(
        "square",
        xyz,
        step,
        f"Square, side {side:.6g} mm, centred on Z at z = 0.9 L, starting at the +X "
        "edge midpoint (side/2, 0) and running counter-clockwise; closed.",
    )


def spiral(total_length_mm: float, step_mm: float = 0.01, coils: int = 5) -> TargetPath:
    """Archimedean spiral r = b * angle at z = 0.9 L, from the Z axis outwards.

    ``b = 0.05 L / (2 pi)``, so consecutive loops are 5 % of L apart; the
    spiral turns counter-clockwise through ``coils`` full turns and is open.

    Args:
        total_length_mm: Robot length L, mm.
        step_mm: Arc-length spacing, mm.
        coils: Number of full turns, integer >= 1.
    """
    length, step = _check_length(total_length_mm), check_step(step_mm)
    coils = _check_count("coils", coils, 5)
    pitch, z = SPIRAL_PITCH_FRACTION * length, HEIGHT_FRACTION * length

    def curve(u: np.ndarray) -> np.ndarray:
        angle = 2.0 * math.pi * coils * u
        r = pitch * coils * u  # = b * angle with b = pitch / (2 pi)
        return np.column_stack([r * np.cos(angle), r * np.sin(angle), np.full_like(u, z)])

    return _planar(
        "spiral",
        sample_curve(curve, step),
        step,
        f"Archimedean spiral r = b*angle, b = 0.05 L/(2 pi), pitch {pitch:.6g} mm, "
        f"{coils} counter-clockwise coils from (0, 0) at z = 0.9 L; open.",
    )


def dual_loop(
    total_length_mm: float, step_mm: float = 0.01, width_mm: float = 60.0, height_mm: float = 30.0
) -> TargetPath:
    """Figure-eight at z = 0.9 L: a lemniscate of Gerono scaled to width x height.

    ``x = (W/2) sin t, y = (H/2) sin 2t``, t in [0, 2 pi]: the crossing point
    sits on the Z axis, where the path starts and ends; the +X lobe is run
    first (clockwise), then the -X lobe. Gerono rather than Bernoulli: its
    native 2:1 aspect is exactly the paper's 60 x 30 mm (Bernoulli's is 2.83:1).

    Args:
        total_length_mm: Robot length L, mm.
        step_mm: Arc-length spacing, mm.
        width_mm: Total x extent, mm.
        height_mm: Total y extent, mm.
    """
    length, step = _check_length(total_length_mm), check_step(step_mm)
    width = positive_finite("width_mm", width_mm, "Pass the x extent in mm, e.g. 60.0.")
    height = positive_finite("height_mm", height_mm, "Pass the y extent in mm, e.g. 30.0.")
    z = HEIGHT_FRACTION * length

    def curve(u: np.ndarray) -> np.ndarray:
        t = 2.0 * math.pi * u
        return np.column_stack([0.5 * width * np.sin(t), 0.5 * height * np.sin(2.0 * t), np.full_like(u, z)])

    xyz = sample_curve(curve, step)
    xyz[-1] = xyz[0]
    return _planar(
        "dual_loop",
        xyz,
        step,
        f"Lemniscate of Gerono x = (W/2) sin t, y = (H/2) sin 2t, W = {width:.6g} "
        f"mm, H = {height:.6g} mm, centred on Z at z = 0.9 L, starting at the "
        "crossing; closed.",
    )


# --------------------------------------------------------------------------- complex
def aim_quaternions(positions_mm: np.ndarray, aim_point_mm: np.ndarray, away: bool = False) -> np.ndarray:
    """Minimal (swing, no twist) rotations taking Z0 onto the aim direction.

    The direction is ``aim - p`` (or ``p - aim`` when ``away``). For a unit
    direction d the shortest rotation from z = (0, 0, 1) is
    ``q = (1 + d_z, -d_y, d_x, 0) / sqrt(2 (1 + d_z))``. Where d is undefined
    (p at the aim point) the identity is used; where d = -z the shortest
    rotation is not unique and a half turn about X is used.

    Args:
        positions_mm: (P, 3) tip positions, mm.
        aim_point_mm: (3,) aim point, mm.
        away: Point the tip z axis away from the aim point instead of at it.

    Returns:
        (P, 4) unit quaternions, w first.
    """
    delta = np.asarray(aim_point_mm, dtype=np.float64) - positions_mm
    delta = -delta if away else delta
    dist = np.linalg.norm(delta, axis=1)
    # Below 1e-9 mm the direction is numerical noise, not a direction.
    defined = dist > 1e-9
    d = np.zeros_like(delta)
    d[defined] = delta[defined] / dist[defined, None]
    quat = np.column_stack([1.0 + d[:, 2], -d[:, 1], d[:, 0], np.zeros(len(d))])
    norm = np.linalg.norm(quat, axis=1)
    swing = defined & (norm > 1e-12)
    quat[swing] /= norm[swing, None]
    quat[~defined] = (1.0, 0.0, 0.0, 0.0)
    quat[defined & ~swing] = (0.0, 1.0, 0.0, 0.0)
    return quat


def _check_count(name: str, value: object, default: int) -> int:
    """Return ``value`` as an int, or raise PathError unless an integer >= 1."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise PathError(f"{name} must be an integer >= 1; got {value!r}. The default is {default}.")
    return int(value)


def _check_aim(aim_point_mm: object, length: float) -> np.ndarray:
    """Return the aim point as a (3,) float array; None means (0, 0, L)."""
    try:
        aim = np.array((0.0, 0.0, length) if aim_point_mm is None else aim_point_mm, dtype=float)
    except (TypeError, ValueError):
        aim = np.full(1, np.nan)
    if aim.shape != (3,) or not np.all(np.isfinite(aim)):
        raise PathError(f"aim_point_mm must be three finite numbers (mm); got {aim_point_mm!r}.")
    return aim


def _descent_curve(
    half: float, length: float, z_end: float, turn: float
) -> Callable[[np.ndarray], np.ndarray]:
    """Spiral descent v -> (h v^2 cos a, h v^2 sin a, (1 - v) L + v z_end), a = turn v^2."""

    def curve(v: np.ndarray) -> np.ndarray:
        r, angle = half * v**2, turn * v**2
        # (1 - v) L + v z_end lands exactly on z_end at v = 1 (no rounding drift).
        z = (1.0 - v) * length + v * z_end
        return np.column_stack([r * np.cos(angle), r * np.sin(angle), z])

    return curve


def complex_path(
    total_length_mm: float,
    step_mm: float = 0.01,
    *,
    square_side_mm: float | None = None,
    descent_coils: int = 3,
    aim_point_mm: tuple[float, float, float] | None = None,
    point_away_from_aim: bool = False,
) -> TargetPath:
    """Spiral descent from the straight tip (0, 0, L) into a square at z = 0.9 L.

    Descent, v in [0, 1]: ``z = (1 - v) L + v 0.9 L``, ``r = h v^2``,
    ``angle = 2 pi descent_coils v^2`` (h = half the square side): the tip
    first drops almost vertically, then widens, and ends at (h, 0, 0.9 L),
    the +X edge midpoint where the counter-clockwise square starts and ends.
    A descent linear in angle would need a tilt of atan(h / 0.1 L) (~67 deg)
    right next to the straight pose to aim at (0, 0, L), which a PCC robot
    cannot do; the v^2 form keeps the aim direction near Z0 there. Even so,
    the 3 x 55 mm, theta <= 100 deg robot can meet the default aim only on
    the first ~8 % of the path (multi-start IPOPT leaves mm errors after);
    ``aim_point_mm=(0, 0, 0), point_away_from_aim=True`` is reachable throughout.

    Args:
        total_length_mm: Robot length L, mm.
        step_mm: Arc-length spacing, mm.
        square_side_mm: Square side, mm; default ``COMPLEX_SIDE_FRACTION * L``.
        descent_coils: Full turns of the descent, integer >= 1.
        aim_point_mm: Point the tip z axis aims at, mm; default (0, 0, L),
            the paper's (0, 0, 165) for its 3 x 55 mm robot.
        point_away_from_aim: Aim the tip z axis away from the point instead.
    """
    length, step = _check_length(total_length_mm), check_step(step_mm)
    side = (
        COMPLEX_SIDE_FRACTION * length
        if square_side_mm is None
        else positive_finite(
            "square_side_mm", square_side_mm, "Pass the square side in mm, or None for 0.473 L."
        )
    )
    coils = _check_count("descent_coils", descent_coils, 3)
    aim = _check_aim(aim_point_mm, length)
    half, z_end = side / 2.0, HEIGHT_FRACTION * length
    upper = sample_curve(_descent_curve(half, length, z_end, 2.0 * math.pi * coils), step)
    lower = straight_polyline(_square_vertices(half, z_end), step)
    xyz = np.concatenate([upper[:-1], lower])  # upper[-1] == lower[0]
    quat = aim_quaternions(xyz, aim, away=point_away_from_aim)
    sense = "away from" if point_away_from_aim else "at"
    return TargetPath(
        "complex",
        xyz,
        quat,
        step,
        f"Spiral descent ({coils} coils, z linear in v, r = h v^2) from (0, 0, L) "
        f"to the +X edge midpoint of a {side:.6g} mm square at z = 0.9 L, then the "
        f"square counter-clockwise; tip z axis points {sense} "
        f"({aim[0]:.6g}, {aim[1]:.6g}, {aim[2]:.6g}) mm, no twist.",
    )


_FACTORIES: dict[str, Callable[[float, float], TargetPath]] = {
    "circle": circle,
    "square": square,
    "spiral": spiral,
    "dual_loop": dual_loop,
    "complex": complex_path,
}


def make_path(name: str, total_length_mm: float, step_mm: float = 0.01) -> TargetPath:
    """Build a named path with its default parameters.

    Args:
        name: One of ``ALL_PATH_NAMES``.
        total_length_mm: Robot length L, mm.
        step_mm: Arc-length spacing, mm.

    Raises:
        PathError: Unknown name or bad length/step.
    """
    factory = _FACTORIES.get(name) if isinstance(name, str) else None
    if factory is None:
        raise PathError(f"unknown path name {name!r}; choose one of {', '.join(ALL_PATH_NAMES)}.")
    return factory(total_length_mm, step_mm)
