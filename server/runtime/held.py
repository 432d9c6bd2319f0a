"""The configuration a robot holds, as a solver output row: what an EXPIRED Solution carries.

A target that was already past its deadline when the loop took it up is not solved; its
Solution (status EXPIRED) carries the configuration the robot holds (the configuration sent
last, core/tracker.py), that configuration's tip pose, NaN for the two error fields (not
computed for this target) and 0 iterations. Building the row costs one forward kinematics: the
cold path (after a stall), never the stream's.
"""

from __future__ import annotations

import ctypes
import math

from pdqik.server.core.dual_quaternion import dq_to_pose
from pdqik.server.core.layout import OUTPUT_EXTRA, OUTPUT_OFFSET
from pdqik.server.core.solver import IkSolver


def held_output(solver: IkSolver, configuration: tuple[float, ...]) -> ctypes.Array[ctypes.c_double]:
    """An output row (layout.OUTPUT_FIELDS after the configuration) of ``configuration`` (what the
    robot holds: the configuration sent last), its tip through ``solver``'s compiled model."""
    x = configuration
    nx = len(x)
    row = (ctypes.c_double * (nx + OUTPUT_EXTRA))()
    for k, value in enumerate(x):
        row[k] = value
    dq = solver.forward_dq(x)
    position, _ = dq_to_pose(dq)
    extra = {
        "tip_dq": [float(v) for v in dq],
        "tip_position_mm": [float(v) for v in position],
        "residual": [math.nan],
        "position_error_mm": [math.nan],
        "orientation_error_rad": [math.nan],
    }
    for name, values in extra.items():
        at = nx + OUTPUT_OFFSET[name]
        for k, value in enumerate(values):
            row[at + k] = value
    return row  # iterations, evaluations, bound mask and status stay 0
