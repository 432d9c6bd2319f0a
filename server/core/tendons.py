"""Actuation space: the cable displacement of every tendon for a PCC configuration.

Model (Webster & Jones 2010, Sec. 3.2): a cable at distance r from the backbone and at angle sigma
about it, running through a section bent by theta in the plane at angle phi, lies on an arc of
length l - r theta cos(phi - sigma). The sections' frames have no twist (Rz(phi) Ry(theta) Rz(-phi)),
so a cable keeps the same angle sigma in every section it runs through. The cables of section i
are anchored at the tip of section i and run from the base through sections 1..i, so

    displacement_mm[i][j] = r_i * sum_{k=1..i} theta_k * cos(phi_k - sigma_ij),
    sigma_ij = offset_i + 2 pi j / count_i.

Sign convention: a positive displacement means the cable is pulled (its length inside the robot
shortens by that many mm, the actuator draws it in); negative means it is paid out. A section bent
towards a cable (phi = sigma, theta > 0) pulls that cable.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from pdqik.server.core.robot import RobotModel


def cable_displacements_mm(robot: RobotModel, config: Sequence[float]) -> tuple[tuple[float, ...], ...]:
    """Displacement of every cable, mm, positive = pulled: one tuple per section, one value per cable.

    Args:
        robot: The robot and its tendon layout.
        config: Flat (theta_1, phi_1, ..., theta_n, phi_n), rad.
    """
    out = []
    for i, section in enumerate(robot.sections):
        layout = section.tendons
        row = []
        for sigma in layout.cable_angles_rad():
            bend = sum(config[2 * k] * math.cos(config[2 * k + 1] - sigma) for k in range(i + 1))
            row.append(layout.radius_mm * bend)
        out.append(tuple(row))
    return tuple(out)
