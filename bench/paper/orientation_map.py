"""Fig. 3's left panel: how many tip orientations the robot can take at each point of the plane.

With the tip held along Z0 a 3-section robot has isolated solutions (6 unknowns, 6 constraints),
so counting distinct solutions per point gives a nearly flat map. What does thin out towards the
workspace boundary is the set of reachable tip *orientations*: at each grid point the same K tip
directions, spread evenly over the cap within ``cone_deg`` of Z0 (a Fibonacci lattice, no twist
about the tip axis, as ``target_paths.aim_quaternions``), are solved with PDQ; a direction counts
as feasible when one of ``tries`` starts (the paper's first guess, then seeded random
configurations) converges. The count, 0..K, is a sampled lower bound on the point's dexterity.
A point farther from the base than the robot's length L (a chord longer than the arcs) is
unreachable in any orientation and counts 0 without being solved.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from pdqik.common.target_paths import aim_quaternions
from pdqik.server.core.solver import IkSolver, SolverOptions, SolveStatus

GOLDEN_ANGLE_RAD = math.pi * (3.0 - math.sqrt(5.0))


def solver_options() -> SolverOptions:
    """PDQ for the map: 100 iterations and no continuation fallback.

    The random starts take the fallback's place; on the quick run's 17 x 17 grid the counts agree
    with the default solver's (300 iterations, continuation) to 0.2 % at an eighth of the time.
    """
    return SolverOptions(max_iterations=100, continuation_steps=0, restore=False, restarts=0)


def cap_directions(count: int, cone_deg: float) -> np.ndarray:
    """(count, 3) unit vectors spread evenly over the cap within ``cone_deg`` of +Z.

    Equal-area bands (z uniform in [cos cone, 1]) with azimuths advancing by the golden angle.
    """
    k = np.arange(count) + 0.5
    z = 1.0 - (1.0 - math.cos(math.radians(cone_deg))) * k / count
    radius = np.sqrt(np.clip(1.0 - z * z, 0.0, None))
    azimuth = GOLDEN_ANGLE_RAD * np.arange(count)
    return np.column_stack([radius * np.cos(azimuth), radius * np.sin(azimuth), z])


def direction_quaternions(directions: np.ndarray) -> np.ndarray:
    """(K, 4) tip quaternions, w first, taking Z0 onto each direction without twist."""
    return aim_quaternions(-np.asarray(directions), np.zeros(3))  # aim - position = direction


def _reached(solver: IkSolver, target: np.ndarray, starts: np.ndarray) -> bool:
    solver.reset()  # the paper's first guess first: it reaches most targets
    if solver.solve_raw(target) == SolveStatus.OK:
        return True
    for start in starts:
        solver.reset(start)
        if solver.solve_raw(target) == SolveStatus.OK:
            return True
    return False


def feasible_orientations(
    solver: IkSolver,
    axis_mm: np.ndarray,
    *,
    z_mm: float,
    length_mm: float,
    quaternions: np.ndarray,
    random_starts: Callable[[], np.ndarray],
    progress: Callable[[int], None] | None = None,
) -> np.ndarray:
    """(G, G) count of feasible tip orientations per grid point, indexed [y, x].

    Args:
        solver: PDQ solver of the robot (its iteration limit suits targets far from a start).
        axis_mm: (G,) grid coordinates of both axes, mm.
        z_mm: Height of the plane, mm.
        length_mm: Robot length L, mm.
        quaternions: (K, 4) tip orientations tried at every point (``direction_quaternions``).
        random_starts: Called once per target for the configurations tried after the first guess.
        progress: Called with the number of grid points finished since the last call.
    """
    counts = np.zeros((axis_mm.size, axis_mm.size), dtype=np.int64)
    for iy, y in enumerate(axis_mm):
        for ix, x in enumerate(axis_mm):
            if math.hypot(x, y, z_mm) > length_mm:
                continue
            targets = np.column_stack([np.tile([x, y, z_mm], (len(quaternions), 1)), quaternions])
            counts[iy, ix] = sum(_reached(solver, t, random_starts()) for t in targets)
        if progress is not None:
            progress(axis_mm.size)
    return counts
