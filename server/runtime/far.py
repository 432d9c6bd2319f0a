"""Best effort for a target beyond the robot's reach, in a bounded number of iterations.

The paper's 100 iterations (and the solver's continuation fallback) spend milliseconds
stretching towards a pose no configuration reaches; a bounded solver started from the
stream solver's warm start keeps the loop's rate, and the stream solver then continues from
its answer, so successive far targets keep stretching the robot towards them.
"""

from __future__ import annotations

from dataclasses import replace

from pdqik.proto.pose import Pose
from pdqik.server.core.robot import RobotModel
from pdqik.server.core.solver import IkSolver, SolverOptions, SolveStatus

#: Iterations allowed for a target beyond the robot's reach.
FAR_MAX_ITERATIONS = 20


def far_options(options: SolverOptions) -> SolverOptions:
    """The stream's solver options with the iteration cap of far targets and no fallbacks."""
    # a retry through sub-targets (continuation) cannot reach it either
    return replace(
        options, max_iterations=min(options.max_iterations, FAR_MAX_ITERATIONS), continuation_steps=0
    )


class FarSolver:
    """The bounded solver of far targets, beside a stream solver.

    Args:
        robot: The robot.
        stream: The stream solver it starts from (its options, less the iterations).

    Attributes:
        solver: The bounded solver; its output buffer holds the last far solve.
    """

    def __init__(self, robot: RobotModel, stream: IkSolver) -> None:
        self.solver = IkSolver(robot, far_options(stream.options), build=stream.build_info)

    def solve_raw(self, stream: IkSolver, pose: Pose) -> int:
        """Solves ``pose`` from ``stream``'s warm start; ``stream`` then continues from the answer.

        Returns:
            The status code (SolveStatus value) of the bounded solve.
        """
        far = self.solver
        far.reset(stream.configuration)
        code = far.solve_raw(pose)
        if code < SolveStatus.INVALID_NUMBER:
            stream.reset(far.configuration)
        return code
