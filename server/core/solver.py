"""The PDQ inverse-kinematics solver (section II-B/C of Wild et al.) and its baselines on the
homogeneous-transform model (``algorithms.py``), all compiled: Python only fills preallocated
buffers and makes one ctypes call per target.

    robot = load_robot("robots/paper3.toml")
    solver = IkSolver(robot)                 # builds or loads the compiled solver
    result = solver.solve(Pose((19.8, 0.0, 148.5)))
    result.status, result.theta_rad, result.position_error_mm

Each solve is warm-started from the previous solution (the first from 0.01 rad for every angle)
and its cost keeps the new configuration close to that previous one (Eq. 9-11).
"""

from __future__ import annotations

import ctypes
import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pdqik.proto.pose import QUATERNION_NORM_TOLERANCE, Pose
from pdqik.server.core.algorithms import SQP_DQ, mode_of
from pdqik.server.core.codegen import BuildInfo, build_library
from pdqik.server.core.errors import (
    InvalidConfigurationError,
    InvalidPoseError,
    SolverBuildError,
    SolverOptionsError,
)
from pdqik.server.core.layout import OUTPUT_EXTRA, OUTPUT_OFFSET, PARAMETERS, STATE_EXTRA, expected_layout
from pdqik.server.core.result import IkResult, SolveStatus
from pdqik.server.core.robot import RobotModel

INITIAL_GUESS_RAD = 0.01  # the paper's first guess for every angle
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


_STATUS = tuple(SolveStatus)
_RESTORE = 2  # PDQ_RESTORE of csrc/pdq_solver.h
_TIP_DQ = OUTPUT_OFFSET["tip_dq"]
_P_MAX_EVALS = PARAMETERS.index("max_evaluations")


class IkSolver:
    """A compiled solver (PDQ or a baseline: SolverOptions.algorithm) for one robot, warm-started
    from its previous solution.

    Not thread-safe: give each thread its own solver (they may share the compiled library).

    Args:
        robot: The robot model.
        options: Solver settings; SolverOptions() gives the paper's.
        build: A library already built for this robot (normally left None: built or loaded here).
    """

    def __init__(
        self, robot: RobotModel, options: SolverOptions | None = None, build: BuildInfo | None = None
    ) -> None:
        self.robot = robot
        self.options = options or SolverOptions()
        self.build_info = build or build_library(robot)
        self._lib = ctypes.CDLL(str(self.build_info.library_path))
        n = robot.n_sections
        self._nx = 2 * n
        layout = (ctypes.c_long * 10)()
        self._lib.pdq_layout(layout)
        expected = expected_layout(n)
        if list(layout) != expected:
            raise SolverBuildError(
                f"compiled solver layout {list(layout)} does not match {expected}; "
                "delete the solver cache folder and start again"
            )
        self._params = (ctypes.c_double * len(PARAMETERS))(*self.options.as_params())
        self._target = (ctypes.c_double * 7)()
        self._target_view = np.frombuffer(memoryview(self._target), dtype=np.float64)
        self._pack = struct.Struct("7d").pack_into  # the cheapest way from Python floats into the buffer
        self._state = (ctypes.c_double * (self._nx + STATE_EXTRA))()
        self._out = (ctypes.c_double * (self._nx + OUTPUT_EXTRA))()
        self._unpack = struct.Struct(f"{self._nx + OUTPUT_EXTRA}d").unpack_from
        fn = self._lib.pdq_solve
        fn.argtypes = [ctypes.c_void_p] * 4
        fn.restype = ctypes.c_int
        self._call = fn
        self._args = tuple(ctypes.addressof(b) for b in (self._params, self._target, self._state, self._out))
        self._fk = self._lib.pdq_forward
        self._fk.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        self._start = (ctypes.c_double * self._nx)()
        self._ref = (ctypes.c_double * self._nx)()
        self._lib.pdq_solve_from.argtypes = [ctypes.c_void_p] * 6 + [ctypes.c_int]
        self._lib.pdq_solve_from.restype = ctypes.c_int
        self._from_args = tuple(
            ctypes.addressof(b)
            for b in (self._params, self._target, self._start, self._ref, self._state, self._out)
        )
        self.reset()

    # -- state -----------------------------------------------------------------------------------
    def reset(self, configuration: Sequence[float] | np.ndarray | None = None) -> None:
        """Sets the warm start: the given configuration, or the paper's 0.01 rad for every angle.

        Raises:
            InvalidConfigurationError: wrong length, non-finite, or theta beyond its bending limit.
        """
        if configuration is None:
            x = np.full(self._nx, INITIAL_GUESS_RAD)
        else:
            x = np.asarray(configuration, dtype=float).reshape(-1)
            if x.shape != (self._nx,) or not np.all(np.isfinite(x)):
                raise InvalidConfigurationError(
                    f"configuration must be {self._nx} finite values (theta_1, phi_1, ...), got {x.tolist()}"
                )
            for i, limit in enumerate(self.robot.max_bending_rad()):
                if abs(x[2 * i]) > limit:
                    raise InvalidConfigurationError(
                        f"theta_{i + 1} = {x[2 * i]:.6g} rad is outside [-{limit:.6g}, {limit:.6g}] rad"
                    )
        self._state[0 : self._nx] = x.tolist()
        self._state[self._nx : self._nx + 8] = self.forward_dq(x).tolist()

    @property
    def library(self) -> ctypes.CDLL:
        """The compiled library (its functions take caller-owned buffers; see csrc/pdq_solver.h)."""
        return self._lib

    @property
    def parameters_address(self) -> int:
        """Address of the parameter vector (layout.PARAMETERS) for calls into the library."""
        return ctypes.addressof(self._params)

    @property
    def target_address(self) -> int:
        """Address of the target buffer of the last solve_raw (7 doubles)."""
        return ctypes.addressof(self._target)

    @property
    def nx(self) -> int:
        """Unknowns: 2 per section (theta_i, phi_i)."""
        return self._nx

    def last_target(self) -> np.ndarray:
        """The target of the last solve_raw: (x_mm, y_mm, z_mm, w, qx, qy, qz), a copy."""
        return self._target_view.copy()

    def tip_position_mm(self, configuration: Sequence[float] | np.ndarray) -> np.ndarray:
        """Tip position (3,) of a configuration, mm, through the compiled model."""
        q = self.forward_dq(configuration)
        w, x, y, z = q[0:4]
        dw, dx, dy, dz = 2.0 * q[4:8]
        # t = 2 d r*, the vector part of the dual quaternion's translation
        return np.array(
            [
                -dw * x + dx * w - dy * z + dz * y,
                -dw * y + dx * z + dy * w - dz * x,
                -dw * z - dx * y + dy * x + dz * w,
            ]
        )

    @property
    def configuration(self) -> tuple[float, ...]:
        """The warm start (the last solution), flat (theta_1, phi_1, ...), rad."""
        return tuple(self._state[0 : self._nx])

    def forward_dq(self, configuration: Sequence[float] | np.ndarray) -> np.ndarray:
        """Tip dual quaternion (8,) of a configuration, through the compiled model."""
        x = (ctypes.c_double * self._nx)(*[float(v) for v in configuration])
        q = (ctypes.c_double * 8)()
        self._fk(ctypes.addressof(x), ctypes.addressof(q))
        return np.array(q[:])

    # -- solving ---------------------------------------------------------------------------------
    def solve(self, target: Pose | Sequence[float] | np.ndarray) -> IkResult:
        """Solves for one target pose, warm-started from the previous solution.

        Args:
            target: A Pose, or 7 numbers (x_mm, y_mm, z_mm, w, qx, qy, qz).

        Raises:
            InvalidPoseError: wrong shape, NaN/inf, or a quaternion norm outside 1 +/- tolerance.
        """
        before = self.configuration
        status = self.solve_raw(target)
        if status >= SolveStatus.INVALID_NUMBER:
            raise self._invalid(status)
        if status != SolveStatus.OK and self.options.restarts:
            from pdqik.server.core.search import Search  # the search imports this module

            search = Search(self, before)
            search.run()
            status = search.finish()
        return self.result_of(status)

    def solve_from(
        self,
        start: Sequence[float] | np.ndarray,
        reference: Sequence[float] | np.ndarray,
        max_evaluations: int = 0,
    ) -> int:
        """One restoration and polish from ``start`` towards the target of the last solve_raw,
        the cost measured from ``reference``, within ``max_evaluations`` (0: the options'
        budget); leaves the result in the output buffer and the warm start like solve_raw, and
        returns the status code (the search's primitive)."""
        self._start[:] = [float(v) for v in start]
        self._ref[:] = [float(v) for v in reference]
        if not max_evaluations:
            return self._lib.pdq_solve_from(*self._from_args, _RESTORE)
        saved = self._params[_P_MAX_EVALS]
        self._params[_P_MAX_EVALS] = float(max_evaluations)
        try:
            return self._lib.pdq_solve_from(*self._from_args, _RESTORE)
        finally:
            self._params[_P_MAX_EVALS] = saved

    def adopt(self, values: Sequence[float]) -> None:
        """Makes ``values`` (an output row of this solver) the output buffer and its configuration
        and tip the warm start, as if the solve that wrote it had been the last."""
        nx = self._nx
        self._out[:] = list(values)
        self._state[0:nx] = list(values[0:nx])
        self._state[nx : nx + 8] = list(values[nx + _TIP_DQ : nx + _TIP_DQ + 8])

    def result_of(self, status: int) -> IkResult:
        """The IkResult of the last solve_raw, which returned ``status`` (a valid SolveStatus),
        read from the output buffer (valid until the next solve of this solver)."""
        return IkResult(_STATUS[status], self._unpack(self._out))

    def solve_raw(self, target: Pose | Sequence[float] | np.ndarray) -> int:
        """Solves into the preallocated output buffer and returns the status code (no exception
        for a non-finite target: INVALID_NUMBER / INVALID_QUATERNION come back as codes).

        Raises:
            InvalidPoseError: the target does not have the shape of a pose.
        """
        try:
            if type(target) is Pose:
                p, o = target.position_mm, target.orientation_wxyz
                if len(p) != 3 or len(o) != 4:
                    raise ValueError
                self._pack(self._target, 0, *p, *o)
            elif type(target) is np.ndarray:
                if target.shape != (7,):
                    raise ValueError
                self._target_view[:] = target
            else:
                values = tuple(target)
                if len(values) != 7:
                    raise ValueError
                self._pack(self._target, 0, *values)
        except (TypeError, ValueError, struct.error):
            raise InvalidPoseError(
                f"target must be a Pose or 7 numbers (x_mm, y_mm, z_mm, w, qx, qy, qz), got {target!r}"
            ) from None
        return self._call(*self._args)

    def raw_output(self) -> ctypes.Array[ctypes.c_double]:
        """The output buffer of the last solve_raw (layout.OUTPUT_FIELDS after the configuration)."""
        return self._out

    def _invalid(self, status: int) -> InvalidPoseError:
        t = list(self._target)
        if status == SolveStatus.INVALID_NUMBER:
            return InvalidPoseError(
                f"target {t} has a NaN or infinite component; send finite numbers "
                "(x_mm, y_mm, z_mm, w, qx, qy, qz)"
            )
        norm = math.sqrt(sum(v * v for v in t[3:7]))
        tol = self.options.quaternion_norm_tolerance
        return InvalidPoseError(
            f"target orientation {t[3:7]} has norm {norm:.6g}, outside 1 +/- {tol:g}; "
            "send a unit quaternion (w, x, y, z)"
        )
