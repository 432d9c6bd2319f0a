"""Robot model: sections base to tip, bending limits and tendon layouts, loaded from TOML."""

from __future__ import annotations

import hashlib
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from pdqik.server.core.errors import RobotFileError

MAX_BENDING_LIMIT_DEG = 180.0  # a PCC arc bent beyond a half turn folds back on itself
MAX_SECTIONS = 32  # far beyond any built robot; keeps generated code bounded
MAX_CABLES_PER_SECTION = 16
ROBOT_ID_CHARS = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")
#: Default motion limits of a robot file without a [motion] table: slow enough for any
#: tendon actuator we know of, fast enough for a hand at 10 mm/s (the paper's paths at 1 kHz
#: need under 3 mm/s of cable and 0.3 rad/s of bending on the paper's robot).
DEFAULT_MAX_CABLE_SPEED_MM_S = 20.0
DEFAULT_MAX_BENDING_SPEED_RAD_S = 2.0
MAX_CABLE_SPEED_LIMIT_MM_S = 10_000.0
MAX_BENDING_SPEED_LIMIT_RAD_S = 1_000.0


@dataclass(frozen=True, slots=True)
class MotionLimits:
    """How fast the published configuration may move (what the actuators can follow).

    Attributes:
        max_cable_speed_mm_s: Largest displacement rate of any cable, mm/s.
        max_bending_speed_rad_s: Largest rate of change of any section's bending vector
            (theta cos phi, theta sin phi), rad/s: |d theta/dt| for bending in a fixed plane,
            theta |d phi/dt| for turning the plane, well defined at theta = 0 where phi is not.
    """

    max_cable_speed_mm_s: float = DEFAULT_MAX_CABLE_SPEED_MM_S
    max_bending_speed_rad_s: float = DEFAULT_MAX_BENDING_SPEED_RAD_S


@dataclass(frozen=True, slots=True)
class TendonLayout:
    """The cables that bend one section.

    Attributes:
        count: Number of cables of this section (3 or more bend it in every direction).
        radius_mm: Distance of the cables from the backbone, mm.
        offset_rad: Angular position of cable 0 about the backbone, measured from the base X axis, rad.
            Cable j sits at offset_rad + 2 pi j / count.
    """

    count: int
    radius_mm: float
    offset_rad: float

    def cable_angles_rad(self) -> tuple[float, ...]:
        """Angular position of every cable of this section about the backbone, rad."""
        return tuple(self.offset_rad + 2.0 * math.pi * j / self.count for j in range(self.count))


@dataclass(frozen=True, slots=True)
class Section:
    """One constant-curvature section.

    Attributes:
        length_mm: Backbone arc length, mm.
        max_bending_rad: Bending limit: the solver keeps |theta| <= max_bending_rad, rad.
        tendons: The cables that bend this section.
    """

    length_mm: float
    max_bending_rad: float
    tendons: TendonLayout


@dataclass(frozen=True, slots=True)
class RobotModel:
    """A multi-section continuum robot, sections listed base to tip.

    Attributes:
        robot_id: Short identifier used in key expressions ([A-Za-z0-9_-]).
        name: Human-readable name.
        sections: The sections, base first.
        motion: The robot's motion limits (the [motion] table of its file, or the defaults).
    """

    robot_id: str
    name: str
    sections: tuple[Section, ...]
    motion: MotionLimits = MotionLimits()

    @property
    def n_sections(self) -> int:
        """Number of sections."""
        return len(self.sections)

    @property
    def total_length_mm(self) -> float:
        """Sum of the section lengths, mm."""
        return sum(s.length_mm for s in self.sections)

    def lengths_mm(self) -> tuple[float, ...]:
        """Section lengths base to tip, mm."""
        return tuple(s.length_mm for s in self.sections)

    def max_bending_rad(self) -> tuple[float, ...]:
        """Bending limits base to tip, rad."""
        return tuple(s.max_bending_rad for s in self.sections)

    def geometry_key(self) -> str:
        """A hash of everything the generated solver code depends on (lengths and limits)."""
        text = ";".join(f"{s.length_mm!r},{s.max_bending_rad!r}" for s in self.sections)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def uniform_robot(
    n_sections: int,
    length_mm: float = 55.0,
    max_bending_deg: float = 100.0,
    robot_id: str | None = None,
    cables: int = 3,
    cable_radius_mm: float = 5.0,
) -> RobotModel:
    """Builds a robot of equal sections in code (the paper's robot is uniform_robot(3)).

    Args:
        n_sections: Number of sections, 1..MAX_SECTIONS.
        length_mm: Length of every section, mm.
        max_bending_deg: Bending limit of every section, deg.
        robot_id: Identifier; defaults to "uniform<n>".
        cables: Cables per section.
        cable_radius_mm: Cable distance from the backbone, mm.
    """
    data = {
        "id": robot_id or f"uniform{n_sections}",
        "name": f"{n_sections} x {length_mm} mm",
        "sections": [
            {
                "length_mm": length_mm,
                "max_bending_deg": max_bending_deg,
                "tendons": {
                    "count": cables,
                    "radius_mm": cable_radius_mm,
                    "offset_deg": 360.0 * i / (cables * max(n_sections, 1)),
                },
            }
            for i in range(n_sections)
        ],
    }
    return robot_from_dict(data, source="uniform_robot()")


def load_robot(path: str | Path) -> RobotModel:
    """Loads and validates a robot file (TOML).

    Raises:
        RobotFileError: the file is missing, is not TOML, or a value is out of range.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise RobotFileError(
            f"cannot read robot file {str(p)!r}: {exc.strerror}; "
            "pass the path of a TOML file such as robots/paper3.toml"
        ) from exc
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise RobotFileError(f"robot file {str(p)!r} is not valid TOML: {exc}") from exc
    return robot_from_dict(data, source=str(p))


def robot_from_dict(data: dict, source: str = "<dict>") -> RobotModel:
    """Validates a parsed robot description and builds the model.

    Raises:
        RobotFileError: a field is missing or outside its allowed range.
    """
    robot_id = _robot_id(data.get("id"), source)
    name = data.get("name", robot_id)
    if not isinstance(name, str):
        raise RobotFileError(f"{source}: field 'name' must be a string, got {name!r}")
    raw = data.get("sections")
    if not isinstance(raw, list) or not raw:
        raise RobotFileError(
            f"{source}: field 'sections' must list 1..{MAX_SECTIONS} sections "
            f"(base to tip, as [[sections]] tables), got {raw!r}"
        )
    if len(raw) > MAX_SECTIONS:
        raise RobotFileError(f"{source}: {len(raw)} sections, allowed 1..{MAX_SECTIONS}")
    sections = tuple(_section(s, f"{source}: sections[{i}]") for i, s in enumerate(raw))
    return RobotModel(robot_id=robot_id, name=name, sections=sections, motion=_motion(data, source))


def _motion(data: dict, source: str) -> MotionLimits:
    raw = data.get("motion", {})
    if not isinstance(raw, dict):
        raise RobotFileError(
            f"{source}: [motion] must be a table with max_cable_speed_mm_s and "
            f"max_bending_speed_rad_s, got {raw!r}"
        )
    unknown = sorted(set(raw) - {"max_cable_speed_mm_s", "max_bending_speed_rad_s"})
    if unknown:
        raise RobotFileError(
            f"{source}: [motion] has unknown field(s) {unknown}; allowed are "
            "max_cable_speed_mm_s and max_bending_speed_rad_s"
        )
    where = f"{source}: motion"
    cable = DEFAULT_MAX_CABLE_SPEED_MM_S
    if "max_cable_speed_mm_s" in raw:
        cable = _number(
            raw, "max_cable_speed_mm_s", where, low=0.0, low_open=True, high=MAX_CABLE_SPEED_LIMIT_MM_S
        )
    bending = DEFAULT_MAX_BENDING_SPEED_RAD_S
    if "max_bending_speed_rad_s" in raw:
        bending = _number(
            raw, "max_bending_speed_rad_s", where, low=0.0, low_open=True, high=MAX_BENDING_SPEED_LIMIT_RAD_S
        )
    return MotionLimits(max_cable_speed_mm_s=cable, max_bending_speed_rad_s=bending)


def _robot_id(value: object, source: str) -> str:
    if not isinstance(value, str) or not value or not set(value) <= ROBOT_ID_CHARS:
        raise RobotFileError(
            f"{source}: field 'id' must be a non-empty string of letters, digits, '_' or '-', got {value!r}"
        )
    return value


def _section(raw: object, where: str) -> Section:
    if not isinstance(raw, dict):
        raise RobotFileError(f"{where} must be a table, got {raw!r}")
    length = _number(raw, "length_mm", where, low=0.0, low_open=True, high=math.inf)
    bend_deg = _number(raw, "max_bending_deg", where, low=0.0, low_open=True, high=MAX_BENDING_LIMIT_DEG)
    tendons = raw.get("tendons")
    if not isinstance(tendons, dict):
        raise RobotFileError(
            f"{where}.tendons must be a table with count, radius_mm and offset_deg, got {tendons!r}"
        )
    count = tendons.get("count")
    if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= MAX_CABLES_PER_SECTION:
        raise RobotFileError(
            f"{where}.tendons.count = {count!r}, allowed an integer in [1, {MAX_CABLES_PER_SECTION}]"
        )
    radius = _number(tendons, "radius_mm", f"{where}.tendons", low=0.0, low_open=True, high=math.inf)
    offset = _number(tendons, "offset_deg", f"{where}.tendons", low=-360.0, low_open=False, high=360.0)
    return Section(
        length_mm=length,
        max_bending_rad=math.radians(bend_deg),
        tendons=TendonLayout(count=count, radius_mm=radius, offset_rad=math.radians(offset)),
    )


def _number(table: dict, key: str, where: str, low: float, low_open: bool, high: float) -> float:
    """Reads a finite number in (low, high] or [low, high]."""
    value = table.get(key)
    left = "(" if low_open else "["
    allowed = f"{left}{low:g}, {high:g}]"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise RobotFileError(f"{where}.{key} = {value!r}, expected a number in {allowed}")
    v = float(value)
    below = v <= low if low_open else v < low
    if not math.isfinite(v):
        raise RobotFileError(f"{where}.{key} = {value!r}, expected a finite number in {allowed}")
    if below or v > high:
        raise RobotFileError(f"{where}.{key} = {value!r} is outside the allowed range {allowed}")
    return v
