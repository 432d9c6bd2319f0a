"""The seeded case families of `pdq-bench robustness`.

* far jumps: reachable poses drawn from configurations uniform within the bending limits, solved
  from the straight robot or warm-started from another such configuration;
* nearby starts: the same, started from the configuration that reaches it disturbed by 0.05 to
  0.3 rad per angle;
* phi-free departures: from the centre pose (0, 0, 0.9 L), tip along Z0, where every phi may
  turn together, 0.01 mm per tick in many directions;
* a figure-eight of two tangent circles through that centre;
* unreachable-then-back episodes on the paper's circle: a target out of reach held for a while,
  then the path again from where it was left.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from pdqik.common.polyline import resample_uniform
from pdqik.common.target_paths import circle
from pdqik.server.core.robot import RobotModel

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])
#: Tip pointing down: the rotation by pi about X.
DOWN = np.array([0.0, 1.0, 0.0, 0.0])


def clipped(robot: RobotModel, x: np.ndarray) -> np.ndarray:
    """x with every theta clipped into its bending limits."""
    limits = np.array(robot.max_bending_rad())
    out = np.array(x, dtype=float)
    out[0::2] = np.clip(out[0::2], -limits, limits)
    return out


def tip_pose_of(robot: RobotModel, x: np.ndarray) -> np.ndarray:
    """The tip pose a configuration reaches (the Eq. 1-3 kinematics of the judge)."""
    from pdqik.bench.robust_judge import tip_pose

    return tip_pose(robot, x)


def centre_mm(robot: RobotModel) -> np.ndarray:
    """The phi-free centre (0, 0, 0.9 L) with the tip along Z0: a 7-value pose."""
    return np.concatenate([[0.0, 0.0, 0.9 * robot.total_length_mm], IDENTITY])


@dataclass(frozen=True)
class TickCase:
    """A stream of targets for the tracker, after it settled on ``settle``.

    Attributes:
        name: What the case is.
        settle: The pose the robot is brought to first (not measured).
        targets: (T, 7) poses, one per tick.
        reachable: (T,) which targets are reachable.
        back_at: For an unreachable episode: the tick at which the robot is back at the pose it
            left and has had time to return there (its configuration is compared with the one
            before the episode); -1 otherwise.
    """

    name: str
    settle: np.ndarray
    targets: np.ndarray
    reachable: np.ndarray
    back_at: int = -1


def phi_free_departures(
    robot: RobotModel, directions: int = 24, ticks: int = 400, step_mm: float = 0.01
) -> Iterator[TickCase]:
    """From the centre, straight lines in ``directions`` directions of the X-Y plane."""
    c = centre_mm(robot)
    for k in range(directions):
        a = 2.0 * math.pi * k / directions
        d = np.array([math.cos(a), math.sin(a), 0.0])
        pos = c[:3] + step_mm * np.arange(1, ticks + 1)[:, None] * d
        targets = np.hstack([pos, np.tile(IDENTITY, (ticks, 1))])
        yield TickCase(f"departure {math.degrees(a):.0f} deg", c, targets, np.ones(ticks, dtype=bool))


def centre_figure_eight(robot: RobotModel, step_mm: float = 0.01, radius_fraction: float = 0.05) -> TickCase:
    """Two circles of radius 0.05 L tangent at the centre, one after the other, from the centre."""
    c = centre_mm(robot)
    r = radius_fraction * robot.total_length_mm
    a = np.linspace(0.0, 2.0 * math.pi, 2001)
    # circle 1 centred at (r, 0), circle 2 at (-r, 0); both start and end at the origin
    one = np.column_stack([r - r * np.cos(a), -r * np.sin(a)])
    two = np.column_stack([-r + r * np.cos(a), -r * np.sin(a)])
    xy = resample_uniform(np.vstack([one, two[1:]]), step_mm)[1:]
    pos = np.column_stack([xy, np.full(len(xy), c[2])])
    targets = np.hstack([pos, np.tile(IDENTITY, (len(pos), 1))])
    return TickCase("figure-eight through the centre", c, targets, np.ones(len(pos), dtype=bool))


def unreachable_episodes(
    robot: RobotModel,
    hold_ticks: int = 100,
    lead_ticks: int = 300,
    return_ticks: int = 2000,
    back_ticks: int = 300,
) -> Iterator[TickCase]:
    """On the paper's circle: ``lead_ticks`` of path, ``hold_ticks`` of an unreachable target, the
    pose it left for ``return_ticks`` (time to come back at the motion limits), then the path
    again from there; the kinds of unreachable below."""
    length = robot.total_length_mm
    path = circle(length, step_mm=0.01).poses()
    start = path[0]
    lead, back = path[1 : lead_ticks + 1], path[lead_ticks : lead_ticks + back_ticks]
    here = lead[-1]
    again = np.tile(here, (return_ticks, 1))
    kinds = {
        "beyond reach": np.concatenate([1.3 * length * here[:3] / np.linalg.norm(here[:3]), IDENTITY]),
        "tip pointing down": np.concatenate([here[:3], DOWN]),
        "beyond reach, low at the side": np.concatenate([[1.1 * length, 0.0, 0.1 * length], IDENTITY]),
    }
    for name, pose in kinds.items():
        targets = np.vstack([lead, np.tile(pose, (hold_ticks, 1)), again, back])
        reachable = np.ones(len(targets), dtype=bool)
        reachable[len(lead) : len(lead) + hold_ticks] = False
        back_at = len(lead) + hold_ticks + return_ticks - 1
        yield TickCase(f"unreachable: {name}", start, targets, reachable, back_at)
