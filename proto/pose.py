"""The tip pose: the value that clients send and the solver takes.

It lives in the contract package so that the client side can build poses without
importing casadi or any server module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import final

IDENTITY_WXYZ: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)

#: Allowed deviation of a target quaternion's norm from 1, everywhere (wire decoders, solver):
#: within it the quaternion is renormalised (clients round-trip through float32 or fixed
#: point), outside it the target is rejected because the client's orientation source is broken.
QUATERNION_NORM_TOLERANCE: float = 1e-3


@final  # solvers dispatch on ``type(target) is Pose``: a subclass would not be taken as one
@dataclass(frozen=True, slots=True)
class Pose:
    """A tip pose in the robot base frame.

    Attributes:
        position_mm: Tip position (x, y, z) in mm, base frame, Z along the straight robot.
        orientation_wxyz: Tip orientation as a unit quaternion (w, x, y, z); it rotates
            base-frame vectors into the tip frame's axes as seen from the base.
    """

    position_mm: tuple[float, float, float]
    orientation_wxyz: tuple[float, float, float, float] = IDENTITY_WXYZ

    def as_tuple(self) -> tuple[float, ...]:
        """Returns (x_mm, y_mm, z_mm, w, qx, qy, qz) as one flat tuple."""
        return (*self.position_mm, *self.orientation_wxyz)

    @staticmethod
    def from_sequence(values: tuple[float, ...] | list[float]) -> Pose:
        """Builds a pose from 7 numbers (x_mm, y_mm, z_mm, w, qx, qy, qz)."""
        v = [float(a) for a in values]
        return Pose((v[0], v[1], v[2]), (v[3], v[4], v[5], v[6]))

    def is_finite(self) -> bool:
        """True when every component is a finite number."""
        return all(math.isfinite(a) for a in self.as_tuple())
