"""Seeded configurations and the independent judge of an answer: the homogeneous-transform
kinematics of Eq. 1-3 (pdqik.server.core.kinematics.forward_transforms), not the solver's
generated code."""

from __future__ import annotations

import numpy as np

from pdqik.server.core import kinematics as kin
from pdqik.server.core.dual_quaternion import matrix_to_quat, rotation_angle_rad


def pose_of(robot, x) -> np.ndarray:
    """Tip pose (x_mm, y_mm, z_mm, w, qx, qy, qz) of a configuration, by Eq. 1-3."""
    t = kin.forward_transforms(robot, x)[-1]
    return np.concatenate([t[:3, 3], matrix_to_quat(t[:3, :3])])


def tip_errors(robot, x, target) -> tuple[float, float]:
    """(position error mm, orientation error rad) of configuration x against a 7-value target."""
    pose = pose_of(robot, x)
    target = np.asarray(target, dtype=float)
    return float(np.linalg.norm(pose[:3] - target[:3])), rotation_angle_rad(pose[3:], target[3:])
