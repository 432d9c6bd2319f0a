"""Motion limits, as libfranka's rate limiting does for joints: the configuration that may be
published, moved from the previous one towards the solver's answer no faster than the actuators
follow.

A stage of its own after the solver: IkSolver.solve keeps returning the exact answer, and whoever
drives a robot (the server, or a library user) passes it through a MotionLimiter:

    limiter = MotionLimiter(solver)            # the robot's [motion] limits
    step = limiter.step(published, result.configuration(), dt_s=0.001)
    publish(step.configuration)                # step.limited: not there yet

The limits (RobotModel.motion) bound every cable's speed (mm/s) and every section's bending-vector
speed b_i = theta_i (cos phi_i, sin phi_i) (rad/s). A step towards a far goal goes along the
straight line in bending-vector space (cables move linearly along it), scaled to the largest share
within both limits; the goal is reached over as many steps as the limits need, continuously.
The computation is compiled with the solver (csrc/pdq_motion.c): about a microsecond a step.

Note that theta, phi and -theta, phi + pi are the same shape: while limiting, each section keeps
the sign of theta it had; the goal's own numbers are published once it is reached.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pdqik.server.core.errors import InvalidConfigurationError
from pdqik.server.core.layout import LIMIT_INFO, LIMITS
from pdqik.server.core.robot import MotionLimits
from pdqik.server.core.solver import IkSolver

#: The longest time step a limiter grants, s: after a stall or a gap the next step moves no more
#: than one period of the default 1 kHz loop (a caller passes its own period as max_dt_s).
DEFAULT_MAX_DT_S = 0.001


@dataclass(frozen=True, slots=True)
class MotionStep:
    """One limited step.

    Attributes:
        configuration: What to publish, flat (theta_1, phi_1, ...), rad.
        limited: True when the limits held it back short of the goal.
        share: The share of the way from the previous configuration to the goal taken, [0, 1].
        cable_change_mm: The largest cable displacement of the step, mm.
        bending_change_rad: The largest change of a section's bending vector in the step, rad.
    """

    configuration: tuple[float, ...]
    limited: bool
    share: float
    cable_change_mm: float
    bending_change_rad: float


class MotionLimiter:
    """Moves configurations towards goals within a robot's motion limits.

    Args:
        solver: A solver of the robot (its compiled library holds the tendon layout).
        limits: The limits (default: the robot's own, RobotModel.motion).
        max_dt_s: The longest time step granted per call, s (see DEFAULT_MAX_DT_S).
    """

    def __init__(
        self, solver: IkSolver, limits: MotionLimits | None = None, max_dt_s: float = DEFAULT_MAX_DT_S
    ) -> None:
        if not (isinstance(max_dt_s, (int, float)) and 0.0 < max_dt_s <= 1.0):
            raise InvalidConfigurationError(f"max_dt_s = {max_dt_s!r}, allowed (0, 1] s")
        self.limits = limits or solver.robot.motion
        self.max_dt_s = float(max_dt_s)
        self._nx = solver.nx
        self._fn = solver.library.pdq_limit
        self._fn.argtypes = [ctypes.c_void_p] * 5
        self._fn.restype = ctypes.c_double
        self._lim = (ctypes.c_double * len(LIMITS))(
            self.limits.max_cable_speed_mm_s, self.limits.max_bending_speed_rad_s, self.max_dt_s
        )
        self._prev = (ctypes.c_double * self._nx)()
        self._goal = (ctypes.c_double * self._nx)()
        self._out = (ctypes.c_double * self._nx)()
        self._info = (ctypes.c_double * len(LIMIT_INFO))()
        self._args = tuple(
            ctypes.addressof(b) for b in (self._lim, self._prev, self._goal, self._out, self._info)
        )

    def step(
        self,
        previous: Sequence[float] | np.ndarray,
        goal: Sequence[float] | np.ndarray,
        dt_s: float | None = None,
    ) -> MotionStep:
        """The configuration to publish ``dt_s`` after ``previous`` on the way to ``goal``.

        Args:
            previous: The configuration published last, flat, rad.
            goal: Where the robot should go (the solver's answer), flat, rad.
            dt_s: Time since the previous configuration was published, s; capped at max_dt_s
                (None: max_dt_s).

        Raises:
            InvalidConfigurationError: wrong length or a non-finite value.
        """
        self._load(self._prev, previous, "previous")
        self._load(self._goal, goal, "goal")
        dt = self.max_dt_s if dt_s is None else min(self.max_dt_s, max(0.0, float(dt_s)))
        self._lim[2] = dt
        share = self._fn(*self._args)
        return MotionStep(tuple(self._out), share < 1.0, share, self._info[1], self._info[2])

    def _load(self, buf: ctypes.Array, values: Sequence[float] | np.ndarray, name: str) -> None:
        v = [float(a) for a in values]
        if len(v) != self._nx or not all(math.isfinite(a) for a in v):
            raise InvalidConfigurationError(
                f"{name} configuration must be {self._nx} finite values (theta_1, phi_1, ...), got {v}"
            )
        buf[:] = v
