"""Cable displacements for the hot path: the tendon model of tendons.py with its cosines precomputed.

tendons.cable_displacements_mm evaluates r * sum_k theta_k cos(phi_k - sigma) with a
cosine per cable and section, about 17 us for the paper's robot in Python. Expanding
cos(phi - sigma) = cos(phi) cos(sigma) + sin(phi) sin(sigma) turns it into two running
sums per section and one multiply-add per cable, with cos/sin(sigma) computed once
per robot; tests/test_cable_map.py checks it against tendons.py.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from .robot import RobotModel


class CableMap:
    """Maps a configuration to every cable's displacement, mm (positive = pulled).

    Args:
        robot: The robot and its tendon layout.
    """

    __slots__ = ("_radii_mm", "_angles")

    def __init__(self, robot: RobotModel) -> None:
        self._radii_mm = tuple(s.tendons.radius_mm for s in robot.sections)
        self._angles = tuple(
            tuple((math.cos(a), math.sin(a)) for a in s.tendons.cable_angles_rad())
            for s in robot.sections
        )

    def displacements_mm(self, config: Sequence[float]) -> list[list[float]]:
        """Per section (base to tip), per cable (SectionInfo order), mm.

        Args:
            config: Flat (theta_1, phi_1, ..., theta_n, phi_n), rad; may be longer
                (e.g. the solver's output buffer): only the first 2n values are read.
        """
        out = []
        a = b = 0.0  # running sum over sections 1..i of theta (cos phi, sin phi)
        for i, radius in enumerate(self._radii_mm):
            theta, phi = config[2 * i], config[2 * i + 1]
            a += theta * math.cos(phi)
            b += theta * math.sin(phi)
            out.append([radius * (c * a + s * b) for c, s in self._angles[i]])
        return out
