"""From the server's answers to the live viewer: one frame per streamed target answered with a
Solution (EXPIRED ones included: the configuration the robot holds).

A ``ViewerRelay`` is a responder's ``on_answer`` hook. It runs in the loop's thread after
the Solution is published and only turns the Answer into one ``Viewer.record`` call, a
write into the shared-memory ring that never waits (the logger process does all Rerun
work). Cable displacements are left to the logger (it computes them from the
configuration with the robot's tendon model), which keeps the loop's share small.

    viewer = Viewer.start(robots, options)
    attach_viewer(viewer, services, loop)   # before the loop runs; no-op when disabled
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Sequence

from pdqik.server.runtime.answer import Answer
from pdqik.server.runtime.loop import ServerLoop
from pdqik.server.runtime.service import RobotService
from pdqik.server.viewer.errors import ViewerError
from pdqik.server.viewer.frame_ring import Frame
from pdqik.server.viewer.viewer import Viewer


class ViewerRelay:
    """Records the answers of one robot into the viewer (loop thread only).

    Args:
        viewer: The running viewer.
        robot_index: The robot's position in the list given to ``Viewer.start``.
        loop: The server loop; its tick count stamps each frame.
        answers: The server's answer sequence, shared by the relays of all its robots: each
            answer takes the next number (1, 2, ...), whether the viewer then keeps, skips
            (--rerun-every) or drops it, so that every frame has a timeline value of its own.
    """

    __slots__ = ("_answers", "_index", "_loop", "_record")

    def __init__(
        self, viewer: Viewer, robot_index: int, loop: ServerLoop, answers: Iterator[int] | None = None
    ) -> None:
        self._record = viewer.record
        self._index = robot_index
        self._loop = loop
        self._answers = itertools.count(1) if answers is None else answers

    def __call__(self, answer: Answer) -> bool:
        """Queues the frame of one answer; False when the viewer skipped or dropped it."""
        result = answer.result()
        return self._record(
            self._index,
            Frame(
                next(self._answers),
                self._loop.tick,
                answer.send_ns,
                int(answer.status),
                answer.missed,
                answer.solve_ns / 1000.0,
                answer.receive_to_publish_ns / 1000.0,
                result.position_error_mm,
                result.orientation_error_rad,
                result.configuration(),
                answer.target.pose.as_tuple(),
                (*result.tip_position_mm, *result.tip_orientation_wxyz),
                None,
            ),
        )


def attach_viewer(viewer: Viewer, services: Sequence[RobotService], loop: ServerLoop) -> int:
    """Makes every service's responder record its answers into ``viewer``.

    The services must be in the order of the robots given to ``Viewer.start``. Attach
    after the warm-up (whose answers are not frames) and before ``loop.run``.

    Returns:
        How many feeds were attached (0 when the viewer is off).

    Raises:
        ViewerError: the services' robots are not the viewer's, in the same order.
    """
    if not viewer.enabled:
        return 0
    served = [s.robot.robot_id for s in services]
    shown = [r.robot_id for r in viewer.robots]
    if served != shown:
        raise ViewerError(
            f"the viewer was started for robots {shown}, the loop serves {served}; "
            "start the Viewer with the served robots, in the same order"
        )
    answers = itertools.count(1)  # one sequence for every robot of the server
    for index, service in enumerate(services):
        service.responder.on_answer = ViewerRelay(viewer, index, loop, answers)
    return len(services)
