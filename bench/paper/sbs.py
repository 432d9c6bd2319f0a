"""Sequential backbone smoothness of a run: Eq. 14 as printed, and the squared form that the
paper's SBS values follow.

A path of P + 1 points has P *path steps*, the differences between consecutive points; the
approach from the first guess (0.01 rad, the straight robot) to the first point is not a path step
and is in neither form. With dphi wrapped into (-pi, pi]:

* ``sbs_eq14 = 1/(n P) sum_k sum_i (|dtheta_i(k)| + |dphi_i(k)|)``, rad per section per step;
* ``sbs_squared = 1/P sum_k sum_i (dtheta_i(k)^2 + dphi_i(k)^2)``, rad^2 per step;
* ``sbs_squared_without_first_step``: the same over k = 2..P.

Why the squared form: along the circle every section's phi turns once, so Eq. 14 cannot go below
2 pi / P (5.05e-4 at the paper's step), about 670 times the paper's 7.53e-7; the squared form has
the floor n (2 pi / P)^2 = 7.65e-7 there, the paper's value within 2 % (the report shows the
whole derivation, computed from the run). Its values scale with the step squared, Eq. 14's with
the step, so a run at another step is compared with the paper's value scaled to that step.

A path that starts on the Z axis (spiral, dual loop, both complex paths) starts where the robot
may turn freely about Z (the solution's phi is free), so its first step carries the turn the
solver picks, not motion along the path: such paths are compared without their first step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pdqik.bench.paper import metrics

PAPER_STEP_MM = 0.01  # the paper's path spacing, at which its SBS values were taken
# Paths whose first point lies on the Z axis (a test checks this against the geometry).
PHI_FREE_START_PATHS = frozenset({"spiral", "dual_loop", "complex", "complex_aim_at_L"})
SQUARED, WITHOUT_FIRST = "sbs_squared", "sbs_squared_without_first_step"


@dataclass(frozen=True)
class Smoothness:
    """The SBS forms of one run (NaN where the run has too few steps for them).

    Attributes:
        eq14: Eq. 14 as printed, rad per section per step.
        squared: Sum over sections of squared steps, averaged over the path steps, rad^2.
        squared_without_first_step: ``squared`` over path steps 2..P, rad^2.
    """

    eq14: float
    squared: float
    squared_without_first_step: float


def smoothness(theta_rad: np.ndarray, phi_rad: np.ndarray) -> Smoothness:
    """The SBS forms of the (K, n) configurations of a run, one row per path point, rad."""
    theta, phi = np.asarray(theta_rad), np.asarray(phi_rad)
    rows = theta.shape[0]
    if rows < 2:
        return Smoothness(math.nan, math.nan, math.nan)
    without_first = metrics.squared_backbone_smoothness(theta[1:], phi[1:]) if rows >= 3 else math.nan
    return Smoothness(
        metrics.sequential_backbone_smoothness(theta, phi),
        metrics.squared_backbone_smoothness(theta, phi),
        without_first,
    )


def compared_field(path_name: str) -> str:
    """The record field compared with the paper's SBS for a path (see the module docstring)."""
    return WITHOUT_FIRST if path_name in PHI_FREE_START_PATHS else SQUARED


def paper_at_step(paper_sbs: float, step_mm: float, power: int = 2) -> float:
    """The paper's SBS scaled from its 0.01 mm step to ``step_mm``.

    Args:
        paper_sbs: The paper's value.
        step_mm: This run's path spacing, mm.
        power: 2 for the squared form, 1 for Eq. 14 (each angle step is proportional to the step).
    """
    return paper_sbs * (step_mm / PAPER_STEP_MM) ** power


def phi_turns(phi_rad: np.ndarray) -> np.ndarray:
    """(n,) full turns of each section's phi along a run: the sum of its wrapped steps / 2 pi."""
    steps = metrics.wrap_angle_rad(np.diff(np.asarray(phi_rad, dtype=np.float64), axis=0))
    return np.asarray(steps).sum(axis=0) / (2.0 * math.pi)


def squared_floor(turns: np.ndarray, steps: int) -> float:
    """Least ``sbs_squared`` of P = ``steps`` path steps whose phi turn ``turns`` times, rad^2.

    A section whose phi turns by 2 pi t over P steps has sum_k dphi^2 >= (2 pi t)^2 / P (Cauchy-
    Schwarz, equality for equal steps); averaged over P steps: sum_i (2 pi t_i / P)^2.
    """
    return float(np.sum((2.0 * math.pi * np.asarray(turns) / steps) ** 2))


def eq14_floor(turns: np.ndarray, steps: int) -> float:
    """Least ``sbs_eq14`` of P = ``steps`` path steps whose phi turn ``turns`` times, rad."""
    t = np.abs(np.asarray(turns))
    return float(2.0 * math.pi * t.sum() / (t.size * steps))


def implied_steps(paper_sbs: float, turns: np.ndarray) -> float:
    """Path steps P at which ``squared_floor(turns, P)`` equals ``paper_sbs``."""
    return float(2.0 * math.pi * math.sqrt(float(np.sum(np.square(turns))) / paper_sbs))
