"""Warming a responder up: the whole answer path run on a small circle before the robot is served,
so that the first real target finds every code path compiled, cached and allocated."""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

from pdqik.proto.codec import encode_target
from pdqik.proto.pose import Pose

if TYPE_CHECKING:  # the responder imports this module
    from pdqik.server.runtime.responder import Responder

#: The client id of the warm-up's targets (never seen on the wire).
WARMUP_CLIENT_ID = "warmup"
_mono = time.monotonic_ns


def warm_up(responder: Responder, solves: int) -> None:
    """Answers ``solves`` targets on a circle, one far target and one undecodable payload,
    publishing nothing and telling ``on_answer`` nothing (the caller resets the state after)."""
    publish_solution, publish_error = responder.publish_solution, responder.publish_error
    on_answer, responder.on_answer = responder.on_answer, None  # warm-up answers are not frames
    responder.publish_solution = responder.publish_error = _discard
    robot_id, length = responder.robot.robot_id, responder.robot.total_length_mm
    try:
        for i in range(solves):
            angle = 2.0 * math.pi * i / max(solves, 1)
            pose = Pose((0.12 * length * math.cos(angle), 0.12 * length * math.sin(angle), 0.9 * length))
            data = encode_target(robot_id, i + 1, pose, _mono(), WARMUP_CLIENT_ID)
            responder.answer(((data, _mono()),))
        far = Pose((0.0, 0.0, -2.0 * length))
        data = encode_target(robot_id, solves + 1, far, _mono(), WARMUP_CLIENT_ID)
        responder.answer(((data, _mono()),))  # the far-target path
        responder.answer(((b"\xff", _mono()),))  # and the error path
    finally:
        responder.publish_solution, responder.publish_error = publish_solution, publish_error
        responder.on_answer = on_answer


def _discard(_data: bytes) -> None:
    """A publish function that sends nothing (warm-up)."""
