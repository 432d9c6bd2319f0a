"""What one solve returns: its status and the configuration found, read from the solver's
output row (layout.OUTPUT_FIELDS) on access so that building a result costs well under a
microsecond on the hot path."""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

from pdqik.server.core.layout import OUTPUT_EXTRA, OUTPUT_OFFSET


class SolveStatus(IntEnum):
    """Outcome of one solve (the server maps it to the wire's status).

    OK says exactly that the returned configuration meets the tolerance (checked on the final
    point, whichever attempt found it). Every other outcome returns the best effort: the
    configuration within the bending limits with the smallest pose residual found.
    """

    OK = 0  # the configuration meets the tolerance (SolverOptions.tol_constraint)
    AT_BOUND = 1  # not reached; the best effort holds a section at its bending limit
    UNREACHABLE = 2  # certainly out of reach: farther than the robot is long, or turned beyond its limits
    NOT_CONVERGED = 3  # no configuration meeting the tolerance found within the caps, budget and restarts
    INVALID_NUMBER = 4  # target had NaN or inf (public API: raised as InvalidPoseError)
    INVALID_QUATERNION = 5  # quaternion norm outside tolerance (public API: raised)


# Offsets of the output row after the configuration (layout.OUTPUT_FIELDS).
_Q, _TIP = OUTPUT_OFFSET["tip_dq"], OUTPUT_OFFSET["tip_position_mm"]
_RES, _POS, _ORI = (
    OUTPUT_OFFSET["residual"],
    OUTPUT_OFFSET["position_error_mm"],
    OUTPUT_OFFSET["orientation_error_rad"],
)
_SOURCE, _SOLVE_STATUS = OUTPUT_OFFSET["source"], OUTPUT_OFFSET["solve_status"]
_ITER, _EVALS, _MASK = (
    OUTPUT_OFFSET["iterations"],
    OUTPUT_OFFSET["evaluations"],
    OUTPUT_OFFSET["at_bound_mask"],
)


class IkResult(NamedTuple):
    """The configuration found for one target and how good it is.

    It holds the solver's output buffer as one immutable tuple and reads the named values from it
    on access, so that building a result costs well under a microsecond on the hot path (a
    NamedTuple: about a third of what a frozen dataclass costs to build).

    Attributes:
        status: SolveStatus.OK when converged; otherwise the best configuration within the limits.
        values: The raw output row (layout.OUTPUT_FIELDS); use the properties below.
    """

    status: SolveStatus
    values: tuple[float, ...]

    @property
    def _nx(self) -> int:
        return len(self.values) - OUTPUT_EXTRA

    @property
    def theta_rad(self) -> tuple[float, ...]:
        """Bending angle per section, base to tip, rad (|theta_i| <= its bending limit)."""
        return self.values[0 : self._nx : 2]

    @property
    def phi_rad(self) -> tuple[float, ...]:
        """Bending-plane angle per section, rad, in (-pi, pi]."""
        return self.values[1 : self._nx : 2]

    def configuration(self) -> tuple[float, ...]:
        """Flat (theta_1, phi_1, ..., theta_n, phi_n), rad."""
        return self.values[0 : self._nx]

    @property
    def tip_dq(self) -> tuple[float, ...]:
        """Achieved tip dual quaternion (8)."""
        return self.values[self._nx + _Q : self._nx + _Q + 8]

    @property
    def tip_position_mm(self) -> tuple[float, float, float]:
        """Achieved tip position, mm."""
        return self.values[self._nx + _TIP : self._nx + _TIP + 3]  # type: ignore[return-value]

    @property
    def tip_orientation_wxyz(self) -> tuple[float, float, float, float]:
        """Achieved tip orientation, unit quaternion (w, x, y, z)."""
        return self.values[self._nx + _Q : self._nx + _Q + 4]  # type: ignore[return-value]

    @property
    def residual(self) -> float:
        """Largest constraint residual at the solution (units: see SolverOptions.tol_constraint)."""
        return self.values[self._nx + _RES]

    @property
    def position_error_mm(self) -> float:
        """Distance from the achieved to the target tip position, mm."""
        return self.values[self._nx + _POS]

    @property
    def orientation_error_rad(self) -> float:
        """Angle of the rotation from the achieved to the target orientation, rad."""
        return self.values[self._nx + _ORI]

    @property
    def iterations(self) -> int:
        """SQP steps taken."""
        return int(self.values[self._nx + _ITER])

    @property
    def evaluations(self) -> int:
        """Model evaluations (each: pose, constraints and Jacobian)."""
        return int(self.values[self._nx + _EVALS])

    @property
    def solve_status(self) -> SolveStatus:
        """The status of the goal when this is a Tracker's answer on its way there (else the
        same as ``status``)."""
        return _STATUSES[int(self.values[self._nx + _SOLVE_STATUS])]

    @property
    def at_bound_mask(self) -> int:
        """Bit i set when section i ends at its bending limit."""
        return int(self.values[self._nx + _MASK])

    @property
    def source(self) -> int:
        """Which attempt found it: 0 the direct SQP (a path step), 1 the restoration (a jump),
        2 the continuation."""
        return int(self.values[self._nx + _SOURCE])

    @property
    def converged(self) -> bool:
        """True when status is OK."""
        return self.status == SolveStatus.OK

    def __repr__(self) -> str:
        return (
            f"IkResult(status={self.status.name}, theta_rad={self.theta_rad}, phi_rad={self.phi_rad}, "
            f"position_error_mm={self.position_error_mm:.3g}, "
            f"orientation_error_rad={self.orientation_error_rad:.3g}, residual={self.residual:.3g}, "
            f"iterations={self.iterations}, at_bound_mask={self.at_bound_mask})"
        )


_STATUSES = tuple(SolveStatus)
_new_result = tuple.__new__


def result_of_row(status: int, values: tuple[float, ...]) -> IkResult:
    """The IkResult of an output row (``values``) whose status code is ``status`` (a valid
    SolveStatus value), built at the least cost: the solver's hot path."""
    return _new_result(IkResult, (_STATUSES[status], values))
