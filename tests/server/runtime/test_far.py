"""Far targets: a bounded best effort from the stream's warm start, which then follows it."""

from __future__ import annotations

from pdqik.proto.pose import Pose
from pdqik.server.core.solver import IkSolver, SolverOptions, SolveStatus
from pdqik.server.runtime.far import FAR_MAX_ITERATIONS, FarSolver, far_options


def test_far_options_cap_the_iterations_and_drop_the_continuation():
    opts = far_options(SolverOptions())
    assert opts.max_iterations == FAR_MAX_ITERATIONS and opts.continuation_steps == 0


def test_a_far_solve_moves_the_streams_warm_start_to_its_answer(paper_robot):
    stream = IkSolver(paper_robot)
    far = FarSolver(paper_robot, stream)
    code = far.solve_raw(stream, Pose((0.0, 0.0, 400.0)))
    assert code < SolveStatus.INVALID_NUMBER
    assert stream.configuration == far.solver.configuration
    assert far.solver.result_of(code).iterations <= FAR_MAX_ITERATIONS
