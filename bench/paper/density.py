"""Fig. 3 (right) of the paper: the number of feasible IK solutions over the X-Y plane at 90 % height.

The paper shows a density map without defining its count. Three counts are computed over the
same grid, and the report repeats their definitions. The figure's left panel is the first:

* feasible tip orientations per point (``orientation_map.py``), which thins out towards the
  workspace boundary;
* distinct feasible solutions with the tip along Z0, defined as follows:

    At every point of a square grid in the plane z = 0.9 L, with the tip held along Z0 (the
    primitive paths' orientation), K configurations are drawn at random (theta_i uniform in
    [0, theta_max], phi_i uniform in [-pi, pi), one seeded generator), and the PDQ solver is run
    from each. A start yields a *feasible solution* when the solver reports OK (residual within
    its constraint tolerance, so tip error well under 1e-3 mm and no bending limit exceeded).
    The point's count is the number of *distinct* feasible configurations: two are the same
    when every section's bending vector (theta cos phi, theta sin phi), which does not depend
    on the sign convention (theta, phi) ~ (-theta, phi + pi) nor on phi at theta = 0, differs by
    at most ``distinct_rad``.

The count is therefore a lower bound on the number of solutions, sampled with K starts; it is
zero where no start converges, which marks the edge of the reachable workspace. On the Z axis the
solutions form a continuous family (the robot may turn about Z), so there every start finds its own.

Because a fixed tip orientation leaves a 3-section robot (6 unknowns, 6 constraints) only isolated
solutions, this count is nearly flat inside the workspace (two solutions almost everywhere), so
it is reported in numbers, not drawn. The third map, ``configuration_density`` (the figure's right
panel), counts positions only: N configurations drawn uniformly as above are put through the
forward kinematics, and the tips within +-``band_fraction`` L of z = 0.9 L are binned over the same
grid. It thins out towards the workspace boundary, the gradient the paper's figure shows.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pdqik.bench.errors import DensityError
from pdqik.bench.paper.evaluation import paper_options
from pdqik.bench.paper.orientation_map import (
    cap_directions,
    direction_quaternions,
    feasible_orientations,
)
from pdqik.bench.paper.orientation_map import solver_options as orientation_solver_options
from pdqik.common.target_paths import HEIGHT_FRACTION
from pdqik.server.core.robot import RobotModel
from pdqik.server.core.solver import IkSolver, SolveStatus


@dataclass(frozen=True)
class DensityOptions:
    """Settings of the feasible-solution map.

    Attributes:
        grid_points: Grid points per axis, integer in [3, 401].
        starts: Random starts K per grid point, integer in [1, 1024].
        seed: Seed of the random starts.
        extent_fraction: Half-width of the grid as a fraction of the robot length L.
        distinct_rad: Largest bending-vector difference of two "same" solutions, rad.
        max_iterations: SQP steps allowed from a random start (far from the target).
        samples: Configurations drawn for the position-only map.
        band_fraction: Half-height of the slab around z = 0.9 L for that map, fraction of L.
        directions: Tip directions K tried per grid point for the orientation map.
        cone_deg: Largest angle of those directions from Z0, deg.
        direction_tries: Starts per direction: the first guess, then random configurations.
    """

    grid_points: int = 41
    starts: int = 32
    seed: int = 0
    extent_fraction: float = 0.5
    distinct_rad: float = 1e-3
    max_iterations: int = 300
    samples: int = 2_000_000
    band_fraction: float = 0.01
    directions: int = 32
    cone_deg: float = 60.0
    direction_tries: int = 4

    def __post_init__(self) -> None:
        for name, low, high in (
            ("grid_points", 3, 401),
            ("starts", 1, 1024),
            ("max_iterations", 1, 100_000),
            ("samples", 1, 100_000_000),
            ("directions", 1, 4096),
            ("direction_tries", 1, 64),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
                raise DensityError(
                    f"{name} = {value!r}, allowed an integer in [{low}, {high}]; "
                    "the defaults (41 points, 32 starts) take about a minute."
                )
        for name, top in (
            ("extent_fraction", 2.0),
            ("distinct_rad", 1.0),
            ("band_fraction", 0.5),
            ("cone_deg", 180.0),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value <= top:
                raise DensityError(
                    f"{name} = {value!r}, allowed a number in (0, {top}]; "
                    "pass a fraction of the robot length L (rad for distinct_rad, deg for cone_deg)."
                )


@dataclass(frozen=True)
class DensityMap:
    """Distinct feasible solutions per grid point.

    Attributes:
        x_mm: (G,) grid x coordinates, mm.
        y_mm: (G,) grid y coordinates, mm.
        z_mm: Height of the plane, mm.
        counts: (G, G) distinct feasible solutions, indexed [y, x].
        configurations: (G, G) sampled configurations whose tip lies in the slab, per grid cell.
        orientations: (G, G) feasible tip orientations of the ``directions`` tried, [y, x].
        starts: Random starts per grid point.
        directions: Tip directions tried per grid point.
        cone_deg: Largest angle of those directions from Z0, deg.
        sections: Sections of the robot.
        pose_reach_mm: Workspace radius with the tip along Z0 (``reach_radius_mm``), mm.
        position_reach_mm: Largest sampled tip radius at 0.9 L, orientation free, mm.
        seconds: Wall-clock time to compute the map, s.
    """

    x_mm: np.ndarray
    y_mm: np.ndarray
    z_mm: float
    counts: np.ndarray
    configurations: np.ndarray
    orientations: np.ndarray
    starts: int
    directions: int
    cone_deg: float
    sections: int
    pose_reach_mm: float
    position_reach_mm: float
    seconds: float

    def spacing_mm(self) -> float:
        """Grid spacing, mm."""
        return float(self.x_mm[1] - self.x_mm[0])


def _bending_vectors(config: np.ndarray) -> np.ndarray:
    theta, phi = config[0::2], config[1::2]
    return np.concatenate([theta * np.cos(phi), theta * np.sin(phi)])


def _count_distinct(found: list[np.ndarray], tolerance: float) -> int:
    kept: list[np.ndarray] = []
    for vector in found:
        if all(np.max(np.abs(vector - other)) > tolerance for other in kept):
            kept.append(vector)
    return len(kept)


def _solutions_at(solver: IkSolver, target: np.ndarray, starts: np.ndarray, tolerance: float) -> int:
    """Distinct feasible configurations reached from each start towards ``target``."""
    nx = starts.shape[1]
    out = solver.raw_output()
    found = []
    for start in starts:
        solver.reset(start)
        if solver.solve_raw(target) == SolveStatus.OK:
            found.append(_bending_vectors(np.array(out[0:nx])))
    return _count_distinct(found, tolerance)


def _random_starts(rng: np.random.Generator, robot: RobotModel, count: int) -> np.ndarray:
    limits = np.array(robot.max_bending_rad())
    theta = rng.uniform(0.0, 1.0, (count, robot.n_sections)) * limits
    phi = rng.uniform(-math.pi, math.pi, (count, robot.n_sections))
    starts = np.empty((count, 2 * robot.n_sections))
    starts[:, 0::2], starts[:, 1::2] = theta, phi
    return starts


def _distinct_map(
    solver: IkSolver,
    robot: RobotModel,
    axis: np.ndarray,
    opts: DensityOptions,
    progress: Callable[[int], None],
) -> np.ndarray:
    """(G, G) distinct feasible solutions with the tip along Z0 (module docstring), [y, x]."""
    rng = np.random.default_rng(opts.seed)
    z = HEIGHT_FRACTION * robot.total_length_mm
    counts = np.zeros((axis.size, axis.size), dtype=np.int64)
    for iy, y in enumerate(axis):
        for ix, x in enumerate(axis):
            starts = _random_starts(rng, robot, opts.starts)
            target = np.array([x, y, z, 1.0, 0.0, 0.0, 0.0])
            counts[iy, ix] = _solutions_at(solver, target, starts, opts.distinct_rad)
        progress(axis.size * opts.starts)
    return counts


def _orientation_map(
    solver: IkSolver,
    robot: RobotModel,
    axis: np.ndarray,
    opts: DensityOptions,
    progress: Callable[[int], None],
) -> np.ndarray:
    """(G, G) feasible tip orientations per grid point (``orientation_map.py``), [y, x]."""
    rng = np.random.default_rng(opts.seed + 3)
    length = robot.total_length_mm
    return feasible_orientations(
        IkSolver(robot, orientation_solver_options(), build=solver.build_info),
        axis,
        z_mm=HEIGHT_FRACTION * length,
        length_mm=length,
        quaternions=direction_quaternions(cap_directions(opts.directions, opts.cone_deg)),
        random_starts=lambda: _random_starts(rng, robot, opts.direction_tries - 1),
        progress=lambda points: progress(points * opts.directions),
    )


def work_units(options: DensityOptions) -> int:
    """Solver targets the maps try (for a progress bar): grid points x (starts + directions)."""
    return options.grid_points**2 * (options.starts + options.directions)


def feasible_solution_density(
    robot: RobotModel, options: DensityOptions | None = None, progress: Callable[[int], None] | None = None
) -> DensityMap:
    """Computes the Fig. 3 maps for ``robot`` (see the module docstring for the definitions).

    Args:
        robot: The robot model.
        options: Grid, starts and tolerances; DensityOptions() by default.
        progress: Called with the work units (``work_units``) finished since the last call.
    """
    opts = options or DensityOptions()
    report = progress or (lambda _units: None)
    solver = IkSolver(robot, paper_options(max_iterations=opts.max_iterations))
    length = robot.total_length_mm
    axis = np.linspace(-opts.extent_fraction * length, opts.extent_fraction * length, opts.grid_points)
    z = HEIGHT_FRACTION * length
    begin = time.perf_counter()
    counts = _distinct_map(solver, robot, axis, opts, report)
    orientations = _orientation_map(solver, robot, axis, opts, report)
    sampled, position_reach = configuration_density(robot, axis, opts)
    return DensityMap(
        axis,
        axis.copy(),
        z,
        counts,
        sampled,
        orientations,
        opts.starts,
        opts.directions,
        opts.cone_deg,
        robot.n_sections,
        reach_radius_mm(robot, opts),
        position_reach,
        time.perf_counter() - begin,
    )


def tip_positions_mm(robot: RobotModel, configs: np.ndarray) -> np.ndarray:
    """Tip positions (N, 3), mm, of N configurations at once (Eq. 1-3, vectorised).

    Each section is a rotation by theta about the axis (-sin phi, cos phi, 0) (that is,
    Rz(phi) Ry(theta) Rz(-phi), as in kinematics.section_transform) and the arc's chord
    l (cos phi (theta/2) sinc^2(theta/2), sin phi (theta/2) sinc^2(theta/2), sinc theta).
    """
    x = np.atleast_2d(np.asarray(configs, dtype=np.float64))
    count = x.shape[0]
    rot = np.broadcast_to(np.eye(3), (count, 3, 3)).copy()
    tip = np.zeros((count, 3))
    for i, length in enumerate(robot.lengths_mm()):
        theta, phi = x[:, 2 * i], x[:, 2 * i + 1]
        ct, st, cp, sp = np.cos(theta), np.sin(theta), np.cos(phi), np.sin(phi)
        half_sinc = np.sinc(theta / (2.0 * math.pi))  # np.sinc(v) = sin(pi v) / (pi v)
        bend = 0.5 * theta * half_sinc**2
        chord = length * np.column_stack([cp * bend, sp * bend, np.sinc(theta / math.pi)])
        u = np.column_stack([-sp, cp, np.zeros(count)])
        cross = np.zeros((count, 3, 3))
        cross[:, 0, 2], cross[:, 1, 2], cross[:, 2, 0], cross[:, 2, 1] = cp, sp, -cp, -sp
        section = (
            ct[:, None, None] * np.eye(3)
            + st[:, None, None] * cross
            + (1.0 - ct)[:, None, None] * u[:, :, None] * u[:, None, :]
        )
        tip = tip + np.einsum("nij,nj->ni", rot, chord)
        rot = np.einsum("nij,njk->nik", rot, section)
    return tip


def configuration_density(
    robot: RobotModel, axis_mm: np.ndarray, options: DensityOptions, chunk: int = 250_000
) -> tuple[np.ndarray, float]:
    """Sampled configurations whose tip falls in each grid cell of the slab at 0.9 L.

    Cells are centred on ``axis_mm`` (uniform spacing) and indexed [y, x]; see the module
    docstring for the sampling.

    Returns:
        (G, G) counts, and the largest distance from the Z axis of a sampled tip within
        +-0.1 % L of z = 0.9 L, mm: a sampled (lower-bound) reach with the orientation free.
    """
    rng = np.random.default_rng(options.seed + 1)
    length = robot.total_length_mm
    z, band = HEIGHT_FRACTION * length, options.band_fraction * length
    step = axis_mm[1] - axis_mm[0]
    edges = np.concatenate([axis_mm - 0.5 * step, [axis_mm[-1] + 0.5 * step]])
    hist = np.zeros((axis_mm.size, axis_mm.size), dtype=np.int64)
    reach = 0.0
    for begin in range(0, options.samples, chunk):
        tip = tip_positions_mm(robot, _random_starts(rng, robot, min(chunk, options.samples - begin)))
        slab = tip[np.abs(tip[:, 2] - z) <= band]
        counts, _, _ = np.histogram2d(slab[:, 1], slab[:, 0], bins=(edges, edges))
        hist += counts.astype(np.int64)
        thin = tip[np.abs(tip[:, 2] - z) <= 1e-3 * length]
        if thin.size:
            reach = max(reach, float(np.hypot(thin[:, 0], thin[:, 1]).max()))
    return hist, reach


def reach_radius_mm(robot: RobotModel, options: DensityOptions | None = None, bisections: int = 24) -> float:
    """Workspace radius at z = 0.9 L with the tip along Z0, mm, by bisection along +X.

    The workspace at fixed height and orientation is a disc (turning every phi by the same angle
    turns the robot about Z), so one direction suffices. A radius counts as reachable when any
    of ``options.starts`` random starts (at least 16) converges there.

    Args:
        robot: The robot model.
        options: Starts, seed and iteration limit (DensityOptions() by default).
        bisections: Halvings of the bracket [0, L]; 24 gives L / 2^24 (~1e-5 mm for 165 mm).
    """
    opts = options or DensityOptions()
    solver = IkSolver(robot, paper_options(max_iterations=opts.max_iterations))
    rng = np.random.default_rng(opts.seed + 2)
    length = robot.total_length_mm
    low, high = 0.0, length
    for _ in range(bisections):
        mid = 0.5 * (low + high)
        target = np.array([mid, 0.0, HEIGHT_FRACTION * length, 1.0, 0.0, 0.0, 0.0])
        starts = _random_starts(rng, robot, max(16, opts.starts))
        if _solutions_at(solver, target, starts, opts.distinct_rad) > 0:
            low = mid
        else:
            high = mid
    return low
