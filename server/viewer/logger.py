"""The logger process: moves every frame from the ring to Rerun in batches (live 10 Hz, file 2 Hz).

It is started by viewer.Viewer with the "spawn" start method through viewer_spec.logger_main
(a fresh interpreter: no copy of the server's Zenoh session or solver state) and is the only
process that imports or calls Rerun. Measured with rerun-sdk 0.41.0 on the 2-vCPU machine:
``rr.log`` inline in the loop cost 390-445 us p50 per frame and a blocked sink stalled it for
seconds, whereas a ring read by a separate process kept the loop's p99 unchanged.

Messages to the parent over ``conn``: ("ready", endpoints) once the sinks are open and the
static data is sent, or ("error", text); at exit ("closed", counts).
"""

from __future__ import annotations

import multiprocessing
import time
from multiprocessing.connection import Connection

import numpy as np
import rerun as rr

from pdqik.server.viewer.frame_ring import FrameRing
from pdqik.server.viewer.scene import VIEWER_EVENTS, blueprint, log_static
from pdqik.server.viewer.sinks import OpenSinks, open_sinks
from pdqik.server.viewer.spec import LoggerSpec, lower_priority
from pdqik.server.viewer.stream import RobotStream, time_columns

FLUSH_TIMEOUT_S = 10.0  # a viewer that stopped reading must not keep the logger from exiting


class FrameLogger:
    """Moves frames from the ring to a recording stream (in the logger process)."""

    def __init__(self, spec: LoggerSpec, ring: FrameRing) -> None:
        self.spec, self.ring = spec, ring
        self.rec = rr.RecordingStream(spec.options.application_id, recording_id=spec.recording_id)
        self.sinks: OpenSinks = open_sinks(self.rec, spec.options, blueprint(spec.robots))
        log_static(self.rec, spec.robots)
        self.streams = [RobotStream(self.rec, r, spec.options) for r in spec.robots]
        self._dropped_seen = 0
        self.unknown_robot_frames = 0

    def step(self) -> int:
        """Sends every frame now in the ring; returns how many."""
        frames = self.ring.read()
        if len(frames) == 0:
            return 0
        robots = frames["robot"]
        if len(self.streams) == 1 and np.all(robots == 0):
            self.streams[0].send(frames)
        else:
            for k, stream in enumerate(self.streams):
                stream.send(frames[robots == k])
            self.unknown_robot_frames += int(np.count_nonzero((robots < 0) | (robots >= len(self.streams))))
        self._note_drops(frames[-1:])
        self.ring.mark_done(len(frames))
        return len(frames)

    def _note_drops(self, last: np.ndarray) -> None:
        dropped = self.ring.frames_dropped
        if dropped == self._dropped_seen:
            return
        text = (
            f"frame ring full: {dropped - self._dropped_seen} frames dropped ({dropped} in all); "
            "the logger fell behind the loop: send fewer frames (--rerun-every) or record to a "
            "file (--rerun save)"
        )
        self._dropped_seen = dropped
        self.rec.send_columns(
            VIEWER_EVENTS, indexes=time_columns(last), columns=rr.TextLog.columns(text=[text], level=["WARN"])
        )

    def run(self, stop, period_s: float) -> None:
        """Steps every ``period_s`` until ``stop`` is set or the parent process is gone."""
        parent = multiprocessing.parent_process()
        while not stop.is_set():
            started = time.monotonic()
            self.step()
            if parent is not None and not parent.is_alive():
                return
            stop.wait(max(0.0, period_s - (time.monotonic() - started)))

    def drain(self) -> None:
        """Sends what is left in the ring (bounded: a ring's worth of reads)."""
        for _ in range(self.ring.layout.capacity + 1):
            if self.step() == 0:
                return

    def close(self) -> None:
        """Drains, flushes (bounded), disconnects and stops the web viewer."""
        try:
            self.drain()
            self.rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
        finally:
            self.rec.disconnect()
            self.sinks.close()

    def counts(self) -> dict:
        """Frames sent per robot and in all, and what the ring counted."""
        return {
            "frames_sent": sum(s.frames_sent for s in self.streams),
            "frames_sent_per_robot": [s.frames_sent for s in self.streams],
            "frames_dropped": self.ring.frames_dropped,
            "unknown_robot_frames": self.unknown_robot_frames,
        }


def run_logger(spec: LoggerSpec, conn: Connection, stop) -> None:
    """The logger process's entry point (multiprocessing target)."""
    try:
        ring = FrameRing.attach(spec.ring_name)
    except Exception as exc:
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
        return
    try:
        logger = FrameLogger(spec, ring)
    except Exception as exc:
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
        ring.close()
        return
    lower_priority(spec.options.logger_priority)  # every thread, Rerun's included (spec.logger_main)
    conn.send(("ready", dict(logger.sinks.endpoints)))
    error = None
    try:
        logger.run(stop, 1.0 / spec.options.batch_rate_hz)
    except Exception as exc:
        error = f"{type(exc).__name__}: {exc}"
    finally:
        try:
            logger.close()
        except Exception as exc:
            error = error or f"{type(exc).__name__} while closing: {exc}"
        counts = logger.counts()
        ring.close()
    conn.send(("closed", {**counts, "error": error}))
