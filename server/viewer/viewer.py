"""The live viewer as the server sees it: ``Viewer.start``, ``record`` per answer, ``close``.

``record`` only writes one record into a shared-memory ring (frame_ring; about 2 us) and
never waits; a separate logger process (viewer_logger) turns the frames into Rerun data.
This module does not import Rerun, so neither does the process that records.
With ``ViewerOptions(mode="off")`` nothing is started and ``record`` returns False at once.

    viewer = Viewer.start(robots, viewer_options_from_args(args))
    try:
        ...  # in the loop, after publishing robot k's solution:
        viewer.record(k, Frame(answer, tick, now_ns, status, missed, solve_us, r2p_us, tip_err_mm,
                               ori_err_rad, config, target_pose, achieved_pose, cables_mm))
    finally:
        stats = viewer.close()  # drains the ring, stops the logger, closes the .rrd
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from pdqik.server.core.robot import RobotModel
from pdqik.server.viewer.errors import ViewerError
from pdqik.server.viewer.frame_ring import Frame, FrameLayout, FrameRing
from pdqik.server.viewer.frame_writer import FrameWriter
from pdqik.server.viewer.options import ViewerOptions
from pdqik.server.viewer.spec import LoggerSpec, describe_priority, logger_main, restore_priority

if TYPE_CHECKING:
    from multiprocessing.connection import Connection
    from multiprocessing.context import SpawnProcess
    from multiprocessing.synchronize import Event

_POLL_S = 0.1
CLOSE_TIMEOUT_S = 60.0  # drain of a full ring plus the final flush, on a loaded 2-vCPU machine


def cable_count(robot: RobotModel) -> int:
    """Cables of a robot, all sections."""
    return sum(s.tendons.count for s in robot.sections)


class Viewer:
    """A running viewer pipeline (or a disabled one); use ``Viewer.start``.

    The loop may call ``record`` (or a writer of ``writers`` directly) from one thread only.
    """

    def __init__(self, robots: Sequence[RobotModel], options: ViewerOptions) -> None:
        self.robots = tuple(robots)
        self.options = options
        self.endpoints: dict = {}
        self.logger_priority = ""
        self._ring: FrameRing | None = None
        self._writers: tuple[FrameWriter, ...] = ()
        # set together by _launch (a disabled viewer has none of them)
        self._process: SpawnProcess | None = None
        self._conn: Connection[Any, Any] | None = None
        self._stop: Event | None = None
        self._every = options.every
        self._counts = [0] * len(self.robots)
        self._offered = self._skipped = 0
        self._final: dict | None = None

    @classmethod
    def start(cls, robots: Sequence[RobotModel], options: ViewerOptions) -> Viewer:
        """Creates the ring, starts the logger process and waits until its sinks are open.

        Raises:
            ViewerError: no robot, or the logger did not become ready (its error is in the text).
        """
        if not robots:
            raise ViewerError("Viewer.start got no robot; pass the served robots, base order")
        viewer = cls(robots, options)
        if options.enabled:
            viewer._launch()
        return viewer

    def _launch(self) -> None:
        layout = FrameLayout(
            self.options.ring_frames,
            max(r.n_sections for r in self.robots),
            max(cable_count(r) for r in self.robots),
        )
        self._ring = FrameRing.create(layout)
        ctx = multiprocessing.get_context("spawn")
        self._conn, child = ctx.Pipe(duplex=False)
        self._stop = ctx.Event()
        spec = LoggerSpec(self._ring.name, self.robots, self.options)
        self._process = ctx.Process(
            target=logger_main, args=(spec, child, self._stop), name="pdqik-viewer-logger", daemon=True
        )
        self._process.start()
        child.close()
        message = self._receive(self.options.startup_timeout_s)
        if message is None or message[0] != "ready":
            reason = message[1] if message is not None else self._silence_reason()
            self._shutdown(CLOSE_TIMEOUT_S)
            raise ViewerError(f"the viewer logger (mode {self.options.mode!r}) did not start: {reason}")
        self.endpoints = message[1]
        pid = self._process.pid
        assert pid is not None  # the process was started above
        self.logger_priority = describe_priority(pid)
        self._writers = tuple(
            self._ring.writer(i, r.n_sections, cable_count(r)) for i, r in enumerate(self.robots)
        )

    def _silence_reason(self) -> str:
        assert self._process is not None  # asked by _launch, once the logger was started
        code = self._process.exitcode
        if code is None:
            return f"no answer within {self.options.startup_timeout_s:g} s"
        return (
            f"the logger process exited with code {code} before it was ready; a script that "
            "starts a Viewer must run its main code under if __name__ == '__main__' (the "
            "logger is started with the spawn method, which imports the main module)"
        )

    def _receive(self, timeout_s: float):
        """The logger's next message, or None on timeout or once the logger has exited."""
        assert self._conn is not None and self._process is not None  # only once _launch started it
        deadline = time.monotonic() + timeout_s
        for _ in range(int(timeout_s / _POLL_S) + 2):
            try:
                if self._conn.poll(min(_POLL_S, max(0.0, deadline - time.monotonic()))):
                    return self._conn.recv()
            except (EOFError, OSError):
                return None
            if not self._process.is_alive() and not self._conn.poll(0):
                return None
            if time.monotonic() >= deadline:
                return None
        return None

    # -- the loop's side ----------------------------------------------------------------------
    @property
    def enabled(self) -> bool:
        """True while frames go to a logger process."""
        return bool(self._writers)

    @property
    def logger_alive(self) -> bool:
        """True while the logger process runs (False when disabled or after it failed)."""
        return self._process is not None and self._process.is_alive()

    @property
    def writers(self) -> tuple[FrameWriter, ...]:
        """One ring writer per robot (empty when disabled); bypasses ``every``."""
        return self._writers

    def record(self, robot_index: int, frame: Frame) -> bool:
        """Queues one frame of robot ``robot_index``; False if disabled, skipped or dropped.

        Never blocks; costs about 1-2 us with warm caches.

        Raises:
            ViewerError: robot_index is not 0..len(robots)-1, or a sequence has the wrong length.
        """
        if not self._writers:
            return False
        if not 0 <= robot_index < len(self._writers):
            raise ViewerError(
                f"robot_index = {robot_index}, allowed 0..{len(self._writers) - 1} "
                "(the position of the robot in the list given to Viewer.start)"
            )
        self._offered += 1
        if self._every > 1:
            count = self._counts[robot_index] = self._counts[robot_index] + 1
            if count % self._every != 1:
                self._skipped += 1
                return False
        return self._writers[robot_index].write(frame)

    # -- counters -----------------------------------------------------------------------------
    @property
    def frames_recorded(self) -> int:
        """Frames the logger has handed to Rerun (in the file, or in the sink's send buffer)."""
        if self._final is not None:
            return self._final["frames_recorded"]
        return self._ring.frames_done if self._ring else 0

    @property
    def frames_dropped(self) -> int:
        """Frames that never reached the recording: the ring was full (the logger fell behind),
        or, once closed, the logger was killed before it sent them (``frames_unsent_at_close``
        in ``stats()``, included here)."""
        if self._final is not None:
            return self._final["frames_dropped"]
        return self._ring.frames_dropped if self._ring else 0

    def stats(self) -> dict:
        """Counters for the server's stats: offered, skipped (every), dropped, recorded, and
        the endpoints, the logger's CPU priority ("SCHED_IDLE", "nice 19", ...) and its error."""
        if self._final is not None:
            return dict(self._final)
        return {
            "mode": self.options.mode,
            "frames_offered": self._offered,
            "frames_skipped": self._skipped,
            "frames_dropped": self.frames_dropped,
            "frames_recorded": self.frames_recorded,
            "frames_unsent_at_close": 0,
            "endpoints": dict(self.endpoints),
            "logger_priority": self.logger_priority,
            "error": None,
        }

    # -- shutdown -----------------------------------------------------------------------------
    def close(self, timeout_s: float = CLOSE_TIMEOUT_S) -> dict:
        """Drains the ring, stops the logger, closes the sinks; returns ``stats()``. Idempotent.

        Args:
            timeout_s: Bound of the whole close, s: past it the logger is killed (what it
                had not sent is lost, and ``stats()["error"]`` says so).
        """
        if self._final is None:
            self._final = self._shutdown(timeout_s)
        return dict(self._final)

    def _shutdown(self, timeout_s: float) -> dict:
        stats = self.stats()
        self._writers = ()
        closed = None
        if self._process is not None:
            deadline = time.monotonic() + timeout_s
            assert self._stop is not None and self._process.pid is not None  # set by _launch
            stats["logger_priority_restored"] = restore_priority(self._process.pid)  # loop ended
            self._stop.set()
            closed = self._await_closed(deadline)
            self._join(deadline)
            if self._process.is_alive():
                self._process.kill()
                self._join(time.monotonic() + 5.0)
            if closed is None:
                self._kill_web_viewer()
        if self._ring is not None:
            ring = self._ring
            # written but never sent: the logger was killed (or starved) before it got to them
            unsent = max(0, ring.frames_written - ring.frames_done)
            stats.update(
                frames_dropped=ring.frames_dropped + unsent,
                frames_recorded=ring.frames_done,
                frames_unsent_at_close=unsent,
            )
            ring.close()
        if closed is not None:
            stats["error"] = closed.get("error")
        elif self._process is not None:
            stats["error"] = f"the logger did not report its end within {timeout_s:g} s"
        if self._conn is not None:
            self._conn.close()
        return stats

    def _join(self, deadline: float) -> None:
        """Waits for the logger's exit until ``deadline`` in short joins, asking is_alive()
        (a waitpid) between them: the exit is seen even when a child of the logger holds
        multiprocessing's sentinel pipe open, on which join() alone would wait it out."""
        assert self._process is not None  # only once _launch started it
        for _ in range(int(max(0.0, deadline - time.monotonic()) / _POLL_S) + 2):
            left = deadline - time.monotonic()
            if left <= 0 or not self._process.is_alive():
                return
            self._process.join(timeout=min(_POLL_S, left))

    def _await_closed(self, deadline: float) -> dict | None:
        for _ in range(8):  # at most: a late "ready"/"error", then "closed"
            message = self._receive(max(0.0, deadline - time.monotonic()))
            if message is None:
                return None
            if message[0] == "closed":
                return message[1]
        return None

    def _kill_web_viewer(self) -> None:
        pid = self.endpoints.get("web_viewer_pid")
        if pid:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGTERM)

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()
