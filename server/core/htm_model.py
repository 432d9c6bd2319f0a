"""The homogeneous-transform (HTM) model of the Jacobian baselines: the tip transform of Eq. 1-3,
its pose error against a target, and the generated CasADi function the C drivers call.

The paper compares PDQ with the pseudo-inverse Jacobian (IJ) method on this model (Buss 2004):
iterate dx = J+(x) e(x) on the pose error e of the HTM chain. The error has six rows, in mm like
the PDQ rows (so that one tolerance means the same accuracy for every algorithm):

* orientation: (L / 2) * 1/2 sum_k Rd[:, k] x R[:, k] = (L / 2) sin(angle) axis, the rotation from
  the target's orientation to the tip's in the base frame (L the robot's length: to first order
  L sin(angle / 2), the PDQ real-part rows' scaling);
* position: (p - pd) / 2, half the position error (the PDQ dual-part rows' scaling).

The target is passed as 12 numbers, ``TARGET_LAYOUT``: Rd column by column, then pd (mm); the
function's first output, the tip, has the same layout. C fills the target once per solve
(``htm_target`` in csrc/pdq_jacobian.c), so that its conversion is not charged to every
evaluation.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from pdqik.server.core.kinematics import chain_transform, chain_transform_symbolic
from pdqik.server.core.robot import RobotModel

#: The generated function's name: (x[2n], target[12]) -> (tip[12], e[6], J[6 x 2n] dense, column-major).
FUNCTION_NAME = "pdq_eval_htm"
#: What the target (and the tip output) holds: R column by column (R_ij at 3 j + i), then p in mm.
TARGET_LAYOUT = ("r00", "r10", "r20", "r01", "r11", "r21", "r02", "r12", "r22", "x_mm", "y_mm", "z_mm")
ROWS = 6


def flatten(rot: Sequence[Sequence[Any]], pos: Sequence[Any]) -> list:
    """(R as 3 rows, p) in the order of ``TARGET_LAYOUT``."""
    return [rot[i][j] for j in range(3) for i in range(3)] + list(pos)


def pose_error_rows(
    rot: Sequence[Sequence[Any]], pos: Sequence[Any], target: Sequence[Any], length_mm: float
) -> list:
    """The six error rows (mm) of the tip (R as 3 rows, p) against ``target`` (``TARGET_LAYOUT``);
    plain arithmetic, so floats and CasADi symbols alike."""
    rd = [[target[3 * j + i] for j in range(3)] for i in range(3)]
    pd = target[9:12]
    turn = [0.0, 0.0, 0.0]
    for k in range(3):
        a = [rd[0][k], rd[1][k], rd[2][k]]  # column k of Rd
        b = [rot[0][k], rot[1][k], rot[2][k]]  # column k of R
        cross = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
        turn = [turn[r] + cross[r] for r in range(3)]
    return [0.25 * length_mm * turn[r] for r in range(3)] + [0.5 * (pos[r] - pd[r]) for r in range(3)]


def pose_error(robot: RobotModel, config: Sequence[float], target: Sequence[float]) -> list[float]:
    """The error rows of a configuration (rad) against a target (``TARGET_LAYOUT``), in Python."""
    rot, pos = chain_transform([float(v) for v in config], robot.lengths_mm())
    return [float(v) for v in pose_error_rows(rot, pos, target, robot.total_length_mm)]


def htm_function(robot: RobotModel) -> Any:
    """The CasADi function ``FUNCTION_NAME``: the HTM tip, its error rows and their Jacobian."""
    import casadi as ca

    x, target = ca.SX.sym("x", 2 * robot.n_sections), ca.SX.sym("target", len(TARGET_LAYOUT))
    rot, pos = chain_transform_symbolic(x, robot.lengths_mm())
    tip = ca.vertcat(*flatten(rot, pos))
    err = ca.vertcat(*pose_error_rows(rot, pos, [target[k] for k in range(12)], robot.total_length_mm))
    return ca.Function(FUNCTION_NAME, [x, target], [tip, err, ca.densify(ca.jacobian(err, x))])
