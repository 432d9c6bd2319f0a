"""Virtual fixtures: the robot's limits, felt.

* BoundaryWall: where the robot cannot follow, the server answers with its best effort (status
  UNREACHABLE, AT_BOUND with a section at its bending limit, or NOT_CONVERGED: the least pose
  error within the bending limits), which the robot holds: the reached tip lies on the boundary
  of what the robot reaches for that orientation, and the commanded tip beyond it. The wall is
  the plane through the reached tip, normal to the gap; it is rendered every tick against the
  *current* command (a stiff spring on the penetration), so the delay of the answers sets only
  where the wall is, never how fast it pushes back. A later best effort moves it; an OK answer
  for a command beyond it (the limit is not there) removes it.
* Resistance: a viscous drag against the command's velocity, (a) while the robot moves at its
  motion limits (LIMITED: the hand outruns the robot), and (b) growing as the configuration
  sent nears a limit: its bending margin (Solution.bending_margin_rad, the least distance of a
  section's bending angle from its limit) or its reach margin (Solution.reach_margin_mm, the
  robot's length minus the tip's distance from the base) inside a zone. A damper is passive:
  it never adds energy, and it tells the hand "slow down, a limit is near" before the wall.
"""

from __future__ import annotations

from dataclasses import dataclass

from pdqik.client.haptic.checks import check_range
from pdqik.client.haptic.rotation import ZERO3, Vec3, dot, norm, scale, sub
from pdqik.client.solution import Solution
from pdqik.proto.status import WireStatus

#: Answers whose configuration is the best effort at the workspace's boundary.
BOUNDARY_STATUSES = frozenset({WireStatus.UNREACHABLE, WireStatus.AT_BOUND, WireStatus.NOT_CONVERGED})


@dataclass(frozen=True)
class FixtureSettings:
    """Virtual fixtures.

    Attributes:
        wall_stiffness_n_per_mm: The boundary wall's stiffness, N per mm of penetration.
        wall_min_gap_mm: A best effort nearer its target than this makes no wall (the solver's
            tolerance), mm.
        wall_clear_mm: An OK answer for a command this far beyond the wall removes it, mm.
        limited_damping_n_s_per_mm: The drag while LIMITED, N per mm/s of the command.
        margin_damping_n_s_per_mm: The drag at a limit (margin 0), N per mm/s; it falls
            linearly to 0 at the edge of the zones below.
        margin_zone_rad: The bending margin below which the drag starts, rad.
        margin_zone_mm: The reach margin below which the drag starts, mm.
    """

    wall_stiffness_n_per_mm: float = 0.5
    wall_min_gap_mm: float = 0.05
    wall_clear_mm: float = 0.5
    limited_damping_n_s_per_mm: float = 0.002
    margin_damping_n_s_per_mm: float = 0.002
    margin_zone_rad: float = 0.15
    margin_zone_mm: float = 2.0

    def __post_init__(self) -> None:
        check_range("wall_stiffness_n_per_mm", self.wall_stiffness_n_per_mm, 0.0, 100.0, "N/mm")
        check_range("wall_min_gap_mm", self.wall_min_gap_mm, 0.0, 100.0, "mm")
        check_range("wall_clear_mm", self.wall_clear_mm, 0.0, 100.0, "mm")
        check_range("limited_damping_n_s_per_mm", self.limited_damping_n_s_per_mm, 0.0, 1.0, "N s/mm")
        check_range("margin_damping_n_s_per_mm", self.margin_damping_n_s_per_mm, 0.0, 1.0, "N s/mm")
        check_range("margin_zone_rad", self.margin_zone_rad, 1e-6, 3.2, "rad")
        check_range("margin_zone_mm", self.margin_zone_mm, 1e-6, 1000.0, "mm")


def effective_status(answer: Solution) -> WireStatus:
    """The status of the configuration sent: a late answer's (DEADLINE_MISSED) is its
    solve_status."""
    return answer.solve_status if answer.status == WireStatus.DEADLINE_MISSED else answer.status


def at_boundary(answer: Solution) -> bool:
    """True when the answer's configuration is a best effort on the workspace's boundary."""
    return effective_status(answer) in BOUNDARY_STATUSES


class BoundaryWall:
    """A wall at the reach boundary, learnt from the answers, rendered against the command.

    Attributes:
        point_mm: A point of the wall (a reached tip), or None while there is no wall.
        normal: The wall's outward unit normal (towards the unreachable side).
        updates, clears: How often the wall was placed or moved, and removed.
    """

    def __init__(self, settings: FixtureSettings) -> None:
        self.settings = settings
        self.point_mm: Vec3 | None = None
        self.normal: Vec3 = ZERO3
        self.updates = self.clears = 0

    def learn(self, answer: Solution, commanded_mm: Vec3) -> None:
        """Places, moves or removes the wall from one new answer and the tip its target commanded."""
        s = self.settings
        reached = answer.tip_position_mm
        gap = sub(commanded_mm, reached)
        size = norm(gap)
        if answer.status in BOUNDARY_STATUSES:  # a late answer may still be moving: not learnt
            if size > s.wall_min_gap_mm:
                self.point_mm, self.normal = reached, scale(gap, 1.0 / size)
                self.updates += 1
            return
        beyond = self.penetration_mm(commanded_mm) > s.wall_clear_mm
        if answer.status == WireStatus.OK and beyond:
            self.point_mm = None  # the robot reached beyond it: the limit is not there
            self.clears += 1

    def penetration_mm(self, command_mm: Vec3) -> float:
        """How far the command is beyond the wall, mm (0 on the free side or without a wall)."""
        if self.point_mm is None:
            return 0.0
        return max(0.0, dot(sub(command_mm, self.point_mm), self.normal))

    def force_n(self, command_mm: Vec3) -> Vec3:
        """The wall's push on the hand, N (base frame): -k d n."""
        depth = self.penetration_mm(command_mm)
        return scale(self.normal, -self.settings.wall_stiffness_n_per_mm * depth) if depth else ZERO3


class Resistance:
    """A damper against the command's velocity: while LIMITED, and near a limit."""

    def __init__(self, settings: FixtureSettings) -> None:
        self.settings = settings

    def damping_n_s_per_mm(self, answer: Solution) -> float:
        """The drag for this answer, N per mm/s."""
        s = self.settings
        near = max(
            1.0 - answer.bending_margin_rad / s.margin_zone_rad,
            1.0 - answer.reach_margin_mm / s.margin_zone_mm,
            0.0,
        )
        limited = s.limited_damping_n_s_per_mm if answer.status == WireStatus.LIMITED else 0.0
        return limited + min(near, 1.0) * s.margin_damping_n_s_per_mm

    def force_n(self, answer: Solution | None, command_velocity_mm_s: Vec3) -> Vec3:
        """-b v, N (base frame)."""
        if answer is None:
            return ZERO3
        b = self.damping_n_s_per_mm(answer)
        return scale(command_velocity_mm_s, -b) if b > 0.0 else ZERO3
