"""Actuation space: the cable displacement of every tendon for a PCC configuration.

Model (Webster & Jones 2010, Sec. 3.2): a cable at distance r from the backbone and at angle sigma
about it, running through a section bent by theta in the plane at angle phi, lies on an arc of
length l - r theta cos(phi - sigma). The sections' frames have no twist (Rz(phi) Ry(theta) Rz(-phi)),
so a cable keeps the same angle sigma in every section it runs through. The cables of section i
are anchored at the tip of section i and run from the base through sections 1..i, so

    displacement_mm[i][j] = r_i * sum_{k=1..i} theta_k * cos(phi_k - sigma_ij),
    sigma_ij = offset_i + 2 pi j / count_i.

Expanded, that is r_i (cos sigma_ij, sin sigma_ij) . sum_{k<=i} b_k with b_k = theta_k (cos phi_k,
sin phi_k) the bending vector of section k: every cable is linear in the bending vectors, and
``cable_matrix`` is that linear map. This module is the model's one home in Python (the Tracker's
cable travel, the viewer, the ROS 2 face and the benchmarks' judge use it); its one C copy,
csrc/pdq_tendons.h, is checked against it.

Sign convention: a positive displacement means the cable is pulled (its length inside the robot
shortens by that many mm, the actuator draws it in); negative means it is paid out. A section bent
towards a cable (phi = sigma, theta > 0) pulls that cable.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from pdqik.server.core.robot import RobotModel


def bending_vectors(config: Sequence[float] | np.ndarray) -> np.ndarray:
    """The bending vectors theta_i (cos phi_i, sin phi_i) of the sections, rad, over the last axis:
    (..., 2n) configurations (theta_1, phi_1, ...) give (..., 2n) vectors (b_1x, b_1y, ...)."""
    x = np.asarray(config, dtype=float)
    out = np.empty_like(x)
    out[..., 0::2] = x[..., 0::2] * np.cos(x[..., 1::2])
    out[..., 1::2] = x[..., 0::2] * np.sin(x[..., 1::2])
    return out


def cable_matrix(robot: RobotModel) -> np.ndarray:
    """M, (cables, 2n), with M @ bending_vectors(config) = every cable's displacement, mm, section
    by section (cable j of section i: r_i (cos sigma_ij, sin sigma_ij) on the columns of the
    sections k <= i)."""
    n = robot.n_sections
    rows = []
    for i, section in enumerate(robot.sections):
        r = section.tendons.radius_mm
        for sigma in section.tendons.cable_angles_rad():
            row = np.zeros(2 * n)
            row[0 : 2 * (i + 1) : 2] = r * math.cos(sigma)
            row[1 : 2 * (i + 1) : 2] = r * math.sin(sigma)
            rows.append(row)
    return np.array(rows) if rows else np.zeros((0, 2 * n))


class Cables:
    """One robot's cables, the matrix built once: their displacements for any configuration.

    Args:
        robot: The robot and its tendon layout.
    """

    def __init__(self, robot: RobotModel) -> None:
        self.matrix = cable_matrix(robot)
        ends = np.cumsum([s.tendons.count for s in robot.sections])
        self._spans = tuple(zip((0, *ends[:-1]), ends, strict=True))

    def displacements_mm(self, config: Sequence[float] | np.ndarray) -> tuple[tuple[float, ...], ...]:
        """Displacement of every cable, mm, positive = pulled: one tuple per section, one value
        per cable, of a flat configuration (theta_1, phi_1, ..., theta_n, phi_n), rad."""
        flat = (self.matrix @ bending_vectors(config)).tolist()
        return tuple(tuple(flat[a:b]) for a, b in self._spans)


def cable_displacements_mm(robot: RobotModel, config: Sequence[float]) -> tuple[tuple[float, ...], ...]:
    """Displacement of every cable, mm, positive = pulled: one tuple per section, one value per cable.

    Args:
        robot: The robot and its tendon layout.
        config: Flat (theta_1, phi_1, ..., theta_n, phi_n), rad.
    """
    return Cables(robot).displacements_mm(config)
