"""How a solver works: its settings (the paper's by default) and what an OK answer guarantees."""

from __future__ import annotations

import math
from dataclasses import dataclass

from pdqik.proto.pose import QUATERNION_NORM_TOLERANCE
from pdqik.server.core.algorithms import SQP_DQ, mode_of
from pdqik.server.core.errors import SolverOptionsError
from pdqik.server.core.layout import PARAMETERS

#: Damped least squares' lambda, mm (see SolverOptions.dls_damping_mm).
DLS_DAMPING_MM = 0.01


@dataclass(frozen=True)
class SolverOptions:
    """Solver settings; defaults are the paper's (optimality 5e-5, step 5e-4, constraint 1e-6).

    Attributes:
        algorithm: What iterates (``algorithms.ALGORITHMS``): "sqp-dq" (PDQ, Eq. 9-12, the default),
            "sqp-htm" (the same SQP driver, no cost, on the HTM pose error), "pinv-jacobian" (the
            paper's IJ: dx = J+ e on the HTM pose error) or "dls-jacobian" (Buss's damped least
            squares). ``algorithms.DESCRIPTIONS`` says more.
        constraint: "subtraction" (Eq. 12) or "division" (Eq. 15-16); sqp-dq only.
        tol_constraint: Largest constraint residual accepted, mm: the rows are the vector parts of
            the dual part (half the position error, mm) and of the real part scaled by the robot
            length L (about half the rotation error times L, mm); the HTM algorithms' pose-error
            rows use the same units, and every answer is checked on the Eq. 12 rows.
        tol_step_rad: Converged when the next step is at most this long (max norm), rad (the SQP
            algorithms: with no cost, the Jacobian ones stop on tol_constraint alone).
        tol_optimality: Converged when |W p| (the projected cost gradient) is at most this (SQP).
        max_iterations: Steps per attempt (the direct one, each polish, each sub-target).
        weight_theta: Cost weight of (delta theta)^2 (Eq. 11: 0.5).
        weight_phi: Cost weight of (delta phi)^2 (Eq. 11: 1.0).
        max_step_rad: Longest step per iteration, rad: keeps far first targets from overshooting.
        dls_damping_mm: lambda of dls-jacobian, mm (the unit of the error rows; J in mm/rad): its
            step solves (J J' + lambda^2 I) y = e. Each iteration leaves a share
            lambda^2 / (sigma^2 + lambda^2) of the error along a singular direction sigma of J.
            0.01 mm is below 0.5 % of J's smallest singular value along the paper's paths (10th
            percentile 2.8 mm/rad for 3 sections, 44 for 12), so there DLS takes the pseudo-inverse's
            iterations; it differs where J is singular: the straight robot, and the planar S-shape
            where the spiral and the dual loop start (measured on 3 sections: of the first 4000
            spiral steps at 0.01 mm, 4 end above the tolerance with 0.01 mm, 8 with 0.03, 28 with 0.1).
        quaternion_norm_tolerance: | |q| - 1 | allowed before a target is rejected; within it q is normalised.
        regularisation: Relative damping of the KKT system, raised automatically when singular.
        max_backtracks: Halvings of a step that does not reduce the merit before giving up.
        continuation_steps: When a target is not reached from the warm start (a jump rather than a
            path), it is approached again through this many sub-targets on the straight path from
            the warm start's tip pose; 0 or 1 (the default) turns this fallback off: the
            restoration and the search's restarts find more jumps in less time.
        max_evaluations: Budget of model evaluations per solve, continuation included, which bounds
            its time (a line search may overrun it by max_backtracks + 2); 0 = no budget. When it
            is spent the best point so far is returned as NOT_CONVERGED.
        restore: When the direct SQP does not meet the tolerance, restore feasibility from the
            warm start with Levenberg-Marquardt on the pose residual (division rows, within the
            bending limits) and polish the cost from there; it also gives the best effort for an
            unreachable target. False keeps the paper's SQP and continuation only.
        restarts: Further starts that IkSolver.solve tries when the warm start's attempts fail
            (pdqik.server.core.search: the warm start turned about the base Z axis, then seeded
            random configurations within the limits), each restored and polished; 0 = none.
        search_seed: Seed of the random starts (the search is deterministic for one seed).
    """

    algorithm: str = SQP_DQ
    constraint: str = "subtraction"
    tol_constraint: float = 1e-6
    tol_step_rad: float = 5e-4
    tol_optimality: float = 5e-5
    max_iterations: int = 100
    weight_theta: float = 0.5
    weight_phi: float = 1.0
    max_step_rad: float = 0.5
    dls_damping_mm: float = DLS_DAMPING_MM
    quaternion_norm_tolerance: float = QUATERNION_NORM_TOLERANCE
    regularisation: float = 1e-12
    max_backtracks: int = 12
    continuation_steps: int = 0
    max_evaluations: int = 0
    restore: bool = True
    restarts: int = 24
    search_seed: int = 0

    def __post_init__(self) -> None:
        mode_of(self.algorithm, self.constraint)  # raises for an unknown algorithm or constraint form
        for name in (
            "tol_constraint",
            "tol_step_rad",
            "tol_optimality",
            "weight_theta",
            "weight_phi",
            "max_step_rad",
            "dls_damping_mm",
            "quaternion_norm_tolerance",
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (0.0 < v < math.inf):
                raise SolverOptionsError(f"{name} = {v!r}, allowed a finite number > 0")
        if not isinstance(self.restore, bool):
            raise SolverOptionsError(f"restore = {self.restore!r}, allowed True or False")
        if not isinstance(self.regularisation, (int, float)) or not 0.0 <= self.regularisation < 1.0:
            raise SolverOptionsError(f"regularisation = {self.regularisation!r}, allowed [0, 1)")
        for name, high in (
            ("max_iterations", 100_000),
            ("max_backtracks", 60),
            ("continuation_steps", 1000),
            ("max_evaluations", 10_000_000),
            ("restarts", 10_000),
            ("search_seed", 2**63 - 1),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= high:
                raise SolverOptionsError(f"{name} = {v!r}, allowed an integer in [0, {high}]")

    def as_params(self) -> list[float]:
        """The C driver's parameter vector, in the order of layout.PARAMETERS."""
        values = {name: getattr(self, name) for name in PARAMETERS if name != "mode"}
        values["mode"] = mode_of(self.algorithm, self.constraint)
        return [float(values[name]) for name in PARAMETERS]


@dataclass(frozen=True, slots=True)
class OkTolerances:
    """What an OK answer guarantees of its tip errors (RobotInfo.ok_*_tolerance_*).

    Attributes:
        position_mm: position_error_mm of an OK answer is at most this, mm.
        orientation_rad: orientation_error_rad of an OK answer is at most this, rad.
    """

    position_mm: float
    orientation_rad: float


def ok_tolerances(options: SolverOptions, length_mm: float) -> OkTolerances:
    """The tip errors an OK answer of a robot of ``length_mm`` stays within.

    OK means every row of the pose residual is at most tol = options.tol_constraint: each
    component of the dual part (d) and L times each of the real part (r) differs from the
    target's by at most tol (pdq_api.c, pose_residual). The tip is t = 2 d r*, so
    |dt| <= 2 (|dd| + |d| |dr|) <= 2 (2 tol + (L / 2)(2 tol / L)) = 6 tol (|d| = |t| / 2 <= L / 2
    within reach), and the rotation between tip and target is 2 |dr| <= 4 tol / L to first
    order; 1 % is added for the higher orders. tests/server/core/test_solver.py checks random
    OK answers against both.
    """
    tol = options.tol_constraint
    return OkTolerances(6.06 * tol, 4.04 * tol / length_mm)
