"""The judge of `pdq-bench robustness`: whether a configuration meets the solver's tolerance, and how
far a robot moves between two configurations, computed with the homogeneous-transform kinematics
of Eq. 1-3 (pdqik.server.core.kinematics.forward_transforms) and the Python tendon model: not the
solver's generated code, so a wrong status cannot agree with itself."""

from __future__ import annotations

import math

import numpy as np

from pdqik.server.core import kinematics as kin
from pdqik.server.core.dual_quaternion import dq_from_pose, matrix_to_quat
from pdqik.server.core.robot import RobotModel
from pdqik.server.core.tendons import bending_vectors, cable_matrix

#: Relative slack of the judge at the tolerance (rounding between two kinematics codes).
SLACK = 1e-6
#: Points per section at which backbone displacement is measured (ends included).
BACKBONE_SAMPLES = 4


def tip_pose(robot: RobotModel, x: np.ndarray) -> np.ndarray:
    """Tip pose (x_mm, y_mm, z_mm, w, qx, qy, qz) by Eq. 1-3."""
    t = kin.forward_transforms(robot, x)[-1]
    return np.concatenate([t[:3, 3], matrix_to_quat(t[:3, :3])])


def residual(robot: RobotModel, x: np.ndarray, target: np.ndarray) -> float:
    """The solver's tolerance measure for configuration x: the largest component of the
    subtraction constraint (Eq. 12, all 8 rows, the real part scaled by L, the nearer sign)."""
    pose = tip_pose(robot, x)
    q = dq_from_pose(pose[:3], pose[3:])
    qd = dq_from_pose(target[:3], target[3:])
    if float(np.dot(q[:4], qd[:4])) < 0.0:
        qd = -qd
    scale = np.array([robot.total_length_mm] * 4 + [1.0] * 4)
    return float(np.max(np.abs(q - qd) * scale))


def status_is_true(robot: RobotModel, x: np.ndarray, target: np.ndarray, ok: bool, tol: float) -> bool:
    """True when "OK" (ok) is said exactly of a configuration that meets the tolerance."""
    r = residual(robot, x, target)
    return r <= tol * (1 + SLACK) + 1e-12 if ok else r > tol * (1 - SLACK)


def errors(robot: RobotModel, x: np.ndarray, target: np.ndarray) -> tuple[float, float]:
    """(position error mm, orientation error rad) of x against target."""
    pose = tip_pose(robot, x)
    c = abs(float(np.dot(pose[3:], target[3:])))
    return float(np.linalg.norm(pose[:3] - target[:3])), 2.0 * math.acos(min(1.0, c))


class Mover:
    """How far a robot moves from one configuration to the next (the per-tick figures)."""

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self._cables = cable_matrix(robot)

    def cables_mm(self, x: np.ndarray) -> np.ndarray:
        """Every cable's displacement, mm (tendons.py, its matrix on the bending vectors)."""
        return self._cables @ bending_vectors(x)

    def backbone_mm(self, x: np.ndarray) -> np.ndarray:
        """Backbone points, (n * (BACKBONE_SAMPLES + 1), 3), mm."""
        return kin.backbone_points(self.robot, x, BACKBONE_SAMPLES).reshape(-1, 3)

    def move(self, a: np.ndarray, b: np.ndarray) -> tuple[float, float, float]:
        """(largest backbone-point displacement mm, largest cable displacement mm, largest change of
        a section's bending vector rad) from a to b."""
        backbone = float(np.max(np.linalg.norm(self.backbone_mm(b) - self.backbone_mm(a), axis=1)))
        cable = float(np.max(np.abs(self.cables_mm(b) - self.cables_mm(a)))) if self._cables.size else 0.0
        db = (bending_vectors(b) - bending_vectors(a)).reshape(-1, 2)
        return backbone, cable, float(np.max(np.linalg.norm(db, axis=1)))


def backbone_bound_mm(robot: RobotModel, dt_s: float) -> float:
    """The largest backbone displacement the bending limit allows in dt_s: every section's bending
    vector moving its most, each turning the rest of the robot (at most L long), mm."""
    return robot.n_sections * robot.motion.max_bending_speed_rad_s * dt_s * robot.total_length_mm
