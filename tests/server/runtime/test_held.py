"""The held configuration as an output row: what an EXPIRED Solution carries."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pdqik.proto.pose import Pose
from pdqik.server.core import kinematics as kin
from pdqik.server.core.layout import OUTPUT_OFFSET
from pdqik.server.core.solver import IkSolver
from pdqik.server.runtime.held import held_output


def test_the_row_holds_the_configuration_its_tip_and_nan_errors(paper_robot):
    solver = IkSolver(paper_robot)
    solver.solve(Pose((19.8, 0.0, 148.5)))
    row = held_output(solver, solver.configuration)
    nx = 2 * paper_robot.n_sections
    assert list(row[:nx]) == list(solver.configuration)
    position, _ = kin.tip_pose(paper_robot, list(solver.configuration))
    tip = row[nx + OUTPUT_OFFSET["tip_position_mm"] : nx + OUTPUT_OFFSET["tip_position_mm"] + 3]
    np.testing.assert_allclose(tip, position, atol=1e-9)
    assert math.isnan(row[nx + OUTPUT_OFFSET["position_error_mm"]])
    assert math.isnan(row[nx + OUTPUT_OFFSET["orientation_error_rad"]])
    assert row[nx + OUTPUT_OFFSET["iterations"]] == 0.0


def test_the_row_does_not_move_the_warm_start(paper_robot):
    solver = IkSolver(paper_robot)
    before = solver.configuration
    held_output(solver, (0.3, 0.1, -0.2, 1.0, 0.5, 2.0))
    assert solver.configuration == pytest.approx(before)
