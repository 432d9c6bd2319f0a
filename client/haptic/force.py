"""Force feedback: a virtual spring from the commanded tip position to the one the robot reached.

Where the robot follows, the two coincide and the force is zero; where the target is out of
reach or beyond the bending limits, the hand feels a pull back towards the reachable tip, which
makes the workspace boundary tangible. The force is saturated for safety, and goes to zero as soon
as the newest solution is older than `stale_after_s` or the server is gone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pdqik.client.errors import ClientOptionsError

ZERO_N = (0.0, 0.0, 0.0)


@dataclass(frozen=True, slots=True)
class SpringLaw:
    """Spring parameters.

    Attributes:
        stiffness_n_per_mm: Spring constant, N/mm.
        max_force_n: Saturation of the force magnitude, N.
        stale_after_s: No fresh solution for this long: zero force, s.
    """

    stiffness_n_per_mm: float = 0.2
    max_force_n: float = 3.0
    stale_after_s: float = 0.05

    def __post_init__(self) -> None:
        for name, value in (
            ("stiffness_n_per_mm", self.stiffness_n_per_mm),
            ("max_force_n", self.max_force_n),
            ("stale_after_s", self.stale_after_s),
        ):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise ClientOptionsError(f"{name} = {value!r}, allowed a finite number >= 0")

    def force_n(
        self,
        commanded_mm: tuple[float, float, float],
        reached_mm: tuple[float, float, float],
        solution_age_s: float,
        server_present: bool = True,
    ) -> tuple[float, float, float]:
        """The force on the hand, N, base frame: k (reached - commanded), saturated; zero when stale.

        Args:
            commanded_mm: The tip position the device commands, mm.
            reached_mm: The tip position of the newest solution, mm.
            solution_age_s: Age of that solution, s.
            server_present: False when the server's liveliness token is gone.
        """
        if not server_present or not solution_age_s <= self.stale_after_s:
            return ZERO_N
        k = self.stiffness_n_per_mm
        f = [k * (r - c) for r, c in zip(reached_mm, commanded_mm, strict=False)]
        norm = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
        if norm > self.max_force_n:
            scale = self.max_force_n / norm
            f = [v * scale for v in f]
        return (f[0], f[1], f[2])
