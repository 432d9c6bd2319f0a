"""The teleoperation scenario of the tests, `pdq-bench teleop` and `pdq-haptic --device
simulated`: a simulated hand on a simulated device steers the robot from the middle of its
workspace out to its reach boundary and pushes beyond it, clutches, moves back while detached,
re-engages and returns into the workspace.

For a robot of length L the robot starts at (0, 0, 0.9 L) with the tip along Z0 (the paper's
circle's plane and orientation); there the paper robot (3 x 55 mm) reaches 0.387 L (63.8 mm)
from the axis, and the hand's intent goes to 0.485 L (80 mm), about 16 mm beyond, with the
device at scale 1 (a device mm is a robot mm).
"""

from __future__ import annotations

from dataclasses import dataclass

from pdqik.client.haptic.devices.model import MM_PER_M
from pdqik.client.haptic.devices.simulated import HandScript, Waypoint
from pdqik.proto.pose import Pose

#: Where the hand's intent goes along +X, as fractions of the robot's length: well inside,
#: beyond the boundary, where it returns to while detached, and back inside after re-engaging.
INSIDE, BEYOND, DETACHED_BACK, RETURN = 0.30, 0.485, 0.12, -0.20


@dataclass(frozen=True)
class Scenario:
    """One scripted run.

    Attributes:
        script: The hand's plan.
        start_pose: The robot's pose at the first engage, mm.
        push_s: (start, end) of the push against the wall, s.
        detached_s: (start, end) of the detached stretch, s.
        device_start_m: Where the handle starts (homing brings it to the centre), m.
    """

    script: HandScript
    start_pose: Pose
    push_s: tuple[float, float]
    detached_s: tuple[float, float]
    device_start_m: tuple[float, float, float]


def wall_scenario(total_length_mm: float) -> Scenario:
    """The scenario for a robot of total_length_mm (intents in the device frame, m)."""
    length_m = total_length_mm / MM_PER_M

    def at(t_s: float, x: float, clutch: bool = False) -> Waypoint:
        return Waypoint(t_s, (x * length_m, 0.0, 0.0), clutch)

    waypoints = (
        at(0.0, 0.0),  # homing, then the engage at the centre
        at(1.0, 0.0),
        at(2.2, INSIDE),  # free motion inside the workspace
        at(2.8, BEYOND),  # out to the boundary and beyond: the wall
        at(4.2, BEYOND, clutch=True),  # held against the wall, then the clutch
        at(4.8, DETACHED_BACK, clutch=True),  # the hand moves back while detached
        at(5.2, DETACHED_BACK),  # re-engage: the robot stays, the device re-anchors
        at(6.7, RETURN),  # back into the workspace
    )
    return Scenario(
        script=HandScript(waypoints, hold_s=1.5),
        start_pose=Pose((0.0, 0.0, 0.9 * total_length_mm)),
        push_s=(3.3, 4.2),
        detached_s=(4.2, 5.2),
        device_start_m=(0.01, -0.006, 0.004),
    )
