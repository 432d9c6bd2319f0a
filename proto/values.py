"""Plain Python values that the codec encodes into the repeated/nested messages.

The encoders accept any object with the same attribute names (duck typing), so a
robot model's own section class works as long as it has these attributes; these
frozen dataclasses are for callers that have none.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True, slots=True)
class SectionStateValues:
    """Configuration of one section (wire message SectionState).

    Attributes:
        theta_rad: Bending angle in rad.
        phi_rad: Direction of the bending plane about Z in rad.
        cable_displacement_mm: Displacement of each cable in mm, SectionInfo order.
    """

    theta_rad: float
    phi_rad: float
    cable_displacement_mm: tuple[float, ...] = field(default_factory=tuple)


@dataclass(frozen=True, slots=True)
class SectionInfoValues:
    """Geometry of one section (wire message SectionInfo).

    Attributes:
        length_mm: Backbone length in mm.
        max_bending_rad: Limit of theta_rad in rad.
        cable_count: Number of cables driving the section.
        cable_radius_mm: Distance of the cables from the backbone in mm.
        cable_offset_rad: Angle of the first cable about Z in rad.
    """

    length_mm: float
    max_bending_rad: float
    cable_count: int
    cable_radius_mm: float
    cable_offset_rad: float = 0.0
