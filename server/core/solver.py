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

import numpy as np

from pdqik.proto.pose import Pose
from pdqik.server.core.codegen import BuildInfo, build_library
from pdqik.server.core.errors import InvalidConfigurationError, InvalidPoseError, SolverBuildError
from pdqik.server.core.layout import (
    OUTPUT_EXTRA,
    OUTPUT_OFFSET,
    PARAMETERS,
    STATE_EXTRA,
    expected_layout,
    state_size,
)
from pdqik.server.core.result import IkResult, SolveStatus, result_of_row
from pdqik.server.core.robot import RobotModel
from pdqik.server.core.solver_options import (  # the solver's settings, imported from here too
    DLS_DAMPING_MM,
    OkTolerances,
    SolverOptions,
    ok_tolerances,
)

__all__ = ["DLS_DAMPING_MM", "INITIAL_GUESS_RAD", "IkResult", "IkSolver", "OkTolerances", "SolveStatus"]
__all__ += ["SolverOptions", "ok_tolerances"]

INITIAL_GUESS_RAD = 0.01  # the paper's first guess for every angle
_RESTORE = 2  # PDQ_RESTORE of csrc/pdq_solver.h
_TIP_DQ = OUTPUT_OFFSET["tip_dq"]
_P_MAX_EVALS = PARAMETERS.index("max_evaluations")
_INVALID = int(SolveStatus.INVALID_NUMBER)
_STATUSES = tuple(SolveStatus)
_new_result = tuple.__new__
_P, _I, _D = ctypes.c_void_p, ctypes.c_int, ctypes.c_double
#: Every function of the compiled library: (argument types, result type); csrc/pdq_solver.h says
#: what each does. Bound once per solver here, the one place that calls into the library.
_FUNCTIONS = {
    "pdq_layout": ([_P], None),
    "pdq_solve": ([_P] * 4, _I),
    "pdq_solve_from": ([_P] * 6 + [_I], _I),
    "pdq_forward": ([_P] * 2, None),
    "pdq_evaluate": ([_P] * 4, _I),
    "pdq_held": ([_P] * 2, None),
    "pdq_limit": ([_P] * 5, _D),
    "pdq_track_hold": ([_P], None),
    "pdq_track_step": ([_P] * 4, _D),
    "pdq_track_answer": ([_P] * 8, _I),
    "pdq_track_send": ([_P] * 7 + [_I], _I),
    "pdq_track_hold_row": ([_P] * 6, _I),
}


def _bind(lib: ctypes.CDLL) -> dict:
    functions = {}
    for name, (argtypes, restype) in _FUNCTIONS.items():
        fn = getattr(lib, name)
        fn.argtypes, fn.restype = argtypes, restype
        functions[name] = fn
    return functions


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
        self._c = _bind(ctypes.CDLL(str(self.build_info.library_path)))
        n = robot.n_sections
        self._nx = 2 * n
        expected = expected_layout(n)
        if self.compiled_layout() != expected:
            raise SolverBuildError(
                f"compiled solver layout {self.compiled_layout()} does not match {expected}; "
                "delete the solver cache folder and start again"
            )
        self._params = (ctypes.c_double * len(PARAMETERS))(*self.options.as_params())
        self._target = (ctypes.c_double * 7)()
        self._target_view = np.frombuffer(memoryview(self._target), dtype=np.float64)
        self._pack = struct.Struct("7d").pack_into  # the cheapest way from Python floats into the buffer
        self._state = (ctypes.c_double * state_size(self._nx))()
        self._out = (ctypes.c_double * (self._nx + OUTPUT_EXTRA))()
        self._unpack = struct.Struct(f"{self._nx + OUTPUT_EXTRA}d").unpack_from
        self._call = self._c["pdq_solve"]
        self._args = tuple(ctypes.addressof(b) for b in (self._params, self._target, self._state, self._out))
        self._start = (ctypes.c_double * self._nx)()
        self._ref = (ctypes.c_double * self._nx)()
        self._from_args = tuple(
            ctypes.addressof(b)
            for b in (self._params, self._target, self._start, self._ref, self._state, self._out)
        )
        self._start_at = self._nx + STATE_EXTRA  # the warm start of the last solve, in the state
        self.reset()

    def compiled_layout(self) -> list[int]:
        """The buffer layout the compiled library reports (pdq_layout; layout.expected_layout)."""
        layout = (ctypes.c_long * 10)()
        self._c["pdq_layout"](ctypes.addressof(layout))
        return list(layout)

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
        self._state[self._start_at : self._start_at + self._nx] = x.tolist()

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
        self._c["pdq_forward"](ctypes.addressof(x), ctypes.addressof(q))
        return np.array(q[:])

    # -- solving ---------------------------------------------------------------------------------
    def solve(self, target: Pose | Sequence[float] | np.ndarray) -> IkResult:
        """Solves for one target pose, warm-started from the previous solution.

        Args:
            target: A Pose, or 7 numbers (x_mm, y_mm, z_mm, w, qx, qy, qz).

        Raises:
            InvalidPoseError: wrong shape, NaN/inf, or a quaternion norm outside 1 +/- tolerance.
        """
        self.load_target(target)
        status = self._call(*self._args)  # solve_raw, one call fewer: the hot path of a library user
        if status:  # not OK: invalid, or the further starts of a search
            if status >= _INVALID:
                raise self._invalid(status)
            if self.options.restarts:
                from pdqik.server.core.search import Search  # the search imports this module

                search = Search(self, self._state[self._start_at : self._start_at + self._nx])
                search.run()
                status = search.finish()
        return _new_result(IkResult, (_STATUSES[status], self._unpack(self._out)))  # result_of_row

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
        solve_from = self._c["pdq_solve_from"]
        if not max_evaluations:
            return solve_from(*self._from_args, _RESTORE)
        saved = self._params[_P_MAX_EVALS]
        self._params[_P_MAX_EVALS] = float(max_evaluations)
        try:
            return solve_from(*self._from_args, _RESTORE)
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
        return result_of_row(status, self._unpack(self._out))

    def solve_raw(self, target: Pose | Sequence[float] | np.ndarray) -> int:
        """Solves into the preallocated output buffer and returns the status code (no exception
        for a non-finite target: INVALID_NUMBER / INVALID_QUATERNION come back as codes).

        Raises:
            InvalidPoseError: the target does not have the shape of a pose.
        """
        self.load_target(target)
        return self._call(*self._args)

    def load_target(self, target: Pose | Sequence[float] | np.ndarray) -> None:
        """Writes ``target`` into the target buffer: what the next solve (or track_answer) is for.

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

    def raw_output(self) -> ctypes.Array[ctypes.c_double]:
        """The output buffer of the last solve_raw (layout.OUTPUT_FIELDS after the configuration)."""
        return self._out

    # -- the compiled motion and tracking stages (caller-owned buffers; csrc/pdq_solver.h) --------
    def evaluate(self, configuration: ctypes.Array, row: ctypes.Array) -> int:
        """Writes the output row of ``configuration`` against the target of the last solve into
        ``row``, as a solve that ended there would (status OK exactly when it meets the
        tolerance, else NOT_CONVERGED); returns that status code."""
        return self._c["pdq_evaluate"](self._args[0], self._args[1], _addr(configuration), _addr(row))

    def held_row(self, configuration: ctypes.Array, row: ctypes.Array) -> None:
        """Writes the output row of ``configuration`` held without a target into ``row``: its tip,
        NaN residual and errors, no iterations (what an EXPIRED answer carries)."""
        self._c["pdq_held"](_addr(configuration), _addr(row))

    def limit(
        self,
        limits: ctypes.Array,
        previous: ctypes.Array,
        goal: ctypes.Array,
        out: ctypes.Array,
        info: ctypes.Array,
    ) -> float:
        """Writes ``previous`` moved towards ``goal`` within ``limits`` (layout.LIMITS) into ``out``
        and what the step took into ``info`` (layout.LIMIT_INFO); returns the share of the way
        taken (1: the goal itself)."""
        return self._c["pdq_limit"](_addr(limits), _addr(previous), _addr(goal), _addr(out), _addr(info))

    def track_hold(self, state: ctypes.Array) -> None:
        """Keeps the motion time granted to this answer (a Tracker's ``state``, layout.TRACK_FIELDS)
        for later: the robot holds."""
        self._c["pdq_track_hold"](_addr(state))

    def track_step(self, state: ctypes.Array, sent: ctypes.Array, info: ctypes.Array) -> float:
        """Moves ``sent`` in place towards the goal in the output buffer within the time granted
        by ``state``; returns the share of the way taken (1: arrived)."""
        return self._c["pdq_track_step"](_addr(state), _addr(sent), self._args[3], _addr(info))

    def track_answer(
        self, state: ctypes.Array, sent: ctypes.Array, row: ctypes.Array, info: ctypes.Array
    ) -> int:
        """A Tracker's answer for the loaded target (load_target): the solve and, unless the answer
        needs a search (returns -1, the solve's result left in the output buffer), the motion
        towards it, the row of what is sent written into ``row``; returns its status code."""
        return self._c["pdq_track_answer"](*self._args, _addr(state), _addr(sent), _addr(row), _addr(info))

    def track_send(
        self, state: ctypes.Array, sent: ctypes.Array, row: ctypes.Array, info: ctypes.Array, code: int
    ) -> int:
        """The last stage of track_answer on its own: ``sent`` moved towards the goal in the output
        buffer (status ``code``), its row written into ``row``; returns its status code."""
        return self._c["pdq_track_send"](
            self._args[0],
            self._args[1],
            self._args[3],
            _addr(state),
            _addr(sent),
            _addr(row),
            _addr(info),
            code,
        )

    def track_hold_row(self, state: ctypes.Array, sent: ctypes.Array, row: ctypes.Array) -> int:
        """The answer while a search goes on: ``sent`` held (its time kept), its row against the
        loaded target written into ``row``; returns its status code."""
        return self._c["pdq_track_hold_row"](
            self._args[0], self._args[1], self._args[3], _addr(state), _addr(sent), _addr(row)
        )

    def track_call(
        self, state: ctypes.Array, sent: ctypes.Array, row: ctypes.Array, info: ctypes.Array
    ) -> tuple:
        """(address of pdq_track_answer, the addresses of its eight arguments): what compiled
        code of its own calls for track_answer (the server's answer step), in the same order."""
        fn = ctypes.cast(self._c["pdq_track_answer"], ctypes.c_void_p).value
        return fn, (*self._args, _addr(state), _addr(sent), _addr(row), _addr(info))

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


def _addr(buffer: ctypes.Array) -> int:
    return ctypes.addressof(buffer)
