"""One robot's frames turned into Rerun columns: a batch of F frames costs ~a dozen send_columns.

Every column is one numpy array handed to ``rr.send_columns`` (the measured fast path of
rerun-sdk 0.41; Python lists per frame cost far more). See viewer_scene for the entity tree.
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from pdqik.proto.status import WireStatus
from pdqik.server.core.robot import RobotModel
from pdqik.server.viewer.geometry import CableModel, batch_geometry
from pdqik.server.viewer.options import ViewerOptions
from pdqik.server.viewer.scene import (
    ANSWER_TIMELINE,
    MISSES_PATH,
    SERIES,
    TICK_TIMELINE,
    TIME_TIMELINE,
    axis_length_mm,
    robot_path,
)

MAX_EVENTS_PER_BATCH = 20  # status changes written per batch; the rest are counted in one line
_WARN = frozenset(
    {
        WireStatus.DEADLINE_MISSED,
        WireStatus.NOT_CONVERGED,
        WireStatus.UNREACHABLE,
        WireStatus.AT_BOUND,
        WireStatus.STALE,
        WireStatus.SUPERSEDED,
    }
)


def status_name(code: int) -> str:
    """The WireStatus name of a code, or ``code <n>`` for an unknown one."""
    try:
        return WireStatus(int(code)).name
    except ValueError:
        return f"code {int(code)}"


def status_level(code: int) -> str:
    """TextLog level of a status: INFO for OK, WARN for degraded answers, ERROR otherwise."""
    if code == WireStatus.OK:
        return "INFO"
    try:
        return "WARN" if WireStatus(int(code)) in _WARN else "ERROR"
    except ValueError:
        return "ERROR"


def time_columns(frames: np.ndarray) -> list[rr.TimeColumn]:
    """The answer, tick and server-clock columns of a batch."""
    return [
        rr.TimeColumn(ANSWER_TIMELINE, sequence=frames["answer"]),
        rr.TimeColumn(TICK_TIMELINE, sequence=frames["tick"]),
        rr.TimeColumn(TIME_TIMELINE, duration=frames["clock_ns"].view("timedelta64[ns]")),
    ]


def _xyzw(poses: np.ndarray) -> np.ndarray:
    """Rerun's (x, y, z, w) quaternions of (x, y, z, qw, qx, qy, qz) poses."""
    return poses[:, [4, 5, 6, 3]]


class RobotStream:
    """Sends the frames of one robot; keeps what spans batches (status, misses, trail).

    Args:
        rec: The recording stream.
        robot: The robot.
        options: Viewer settings (samples per section, trail length).
    """

    def __init__(self, rec: rr.RecordingStream, robot: RobotModel, options: ViewerOptions) -> None:
        self.rec, self.robot = rec, robot
        self.path = robot_path(robot)
        self._lengths = np.array(robot.lengths_mm())
        self._samples = options.samples_per_section
        self._axis_mm = axis_length_mm(robot)
        self._cables = CableModel(robot)
        self._trail = np.empty((0, 3))
        self._trail_frames = options.trail_frames
        self._last_status: int | None = None
        self._misses = 0
        self.frames_sent = 0

    def send(self, frames: np.ndarray) -> None:
        """Sends a batch of this robot's frames (ring records, oldest first)."""
        if len(frames) == 0:
            return
        idx = time_columns(frames)
        config = frames["config"][:, : self.robot.n_sections]
        self._send_shapes(idx, config, len(frames))
        self._send_poses(idx, frames)
        self._send_series(idx, frames, config)
        self._send_events(frames)
        self.frames_sent += len(frames)

    def _send_shapes(self, idx: list, config: np.ndarray, f: int) -> None:
        n = self.robot.n_sections
        geo = batch_geometry(self._lengths, config, self._samples)
        strips = geo.backbones_mm.astype(np.float32).reshape(f * n, self._samples + 1, 3)
        self.rec.send_columns(
            f"{self.path}/backbone",
            indexes=idx,
            columns=rr.LineStrips3D.columns(strips=strips).partition(np.full(f, n)),
        )
        # Column k of a rotation is the end frame's k-th axis: three arrows per section end.
        vectors = (np.swapaxes(geo.end_rotations, -1, -2) * self._axis_mm).reshape(f * n * 3, 3)
        origins = np.repeat(geo.end_positions_mm, 3, axis=1).reshape(f * n * 3, 3)
        self.rec.send_columns(
            f"{self.path}/section_frames",
            indexes=idx,
            columns=rr.Arrows3D.columns(
                origins=origins.astype(np.float32), vectors=vectors.astype(np.float32)
            ).partition(np.full(f, 3 * n)),
        )

    def _send_poses(self, idx: list, frames: np.ndarray) -> None:
        for name, field in (("target", "target_pose"), ("tip", "achieved_pose")):
            poses = frames[field]
            self.rec.send_columns(
                f"{self.path}/{name}",
                indexes=idx,
                columns=rr.Transform3D.columns(translation=poses[:, :3], quaternion=_xyzw(poses)),
            )
        tips = frames["achieved_pose"][:, :3]
        self._trail = np.concatenate((self._trail, tips))[-self._trail_frames :]
        # The trail is one strip per batch, stamped with the batch's last frame.
        last = frames[-1:]
        self.rec.send_columns(
            f"{self.path}/tip_trail",
            indexes=time_columns(last),
            columns=rr.LineStrips3D.columns(strips=self._trail[None].astype(np.float32)),
        )

    def _send_series(self, idx: list, frames: np.ndarray, config: np.ndarray) -> None:
        for path, field, _label in SERIES:
            self.rec.send_columns(
                f"{self.path}/{path}",
                indexes=idx,
                columns=rr.Scalars.columns(scalars=frames[field].astype(np.float64)),
            )
        misses = self._misses + np.cumsum(frames["deadline_missed"] != 0)
        self._misses = int(misses[-1])
        self.rec.send_columns(
            f"{self.path}/{MISSES_PATH}",
            indexes=idx,
            columns=rr.Scalars.columns(scalars=misses.astype(np.float64)),
        )
        m = self._cables.n_cables
        if m:
            cables = frames["cables_mm"][:, :m].copy()
            missing = np.isnan(cables).any(axis=1)
            if missing.any():
                cables[missing] = self._cables.displacements_mm(config[missing])
            self.rec.send_columns(
                f"{self.path}/cables_mm",
                indexes=idx,
                columns=rr.Scalars.columns(scalars=cables.reshape(-1)).partition(np.full(len(frames), m)),
            )

    def _send_events(self, frames: np.ndarray) -> None:
        status = frames["status"]
        previous = np.concatenate(([-1 if self._last_status is None else self._last_status], status[:-1]))
        changed = np.flatnonzero(status != previous)
        self._last_status = int(status[-1])
        if changed.size == 0:
            return
        shown = changed[:MAX_EVENTS_PER_BATCH]
        texts, levels = [], []
        for i in shown:
            before = "start" if previous[i] < 0 else status_name(previous[i])
            texts.append(
                f"{self.robot.robot_id}: {before} -> {status_name(status[i])} "
                f"(answer {int(frames['answer'][i])}, tick {int(frames['tick'][i])})"
            )
            levels.append(status_level(int(status[i])))
        if changed.size > shown.size:
            texts[-1] += f"; {changed.size - shown.size} more status changes in this batch"
        self.rec.send_columns(
            f"{self.path}/events",
            indexes=time_columns(frames[shown]),
            columns=rr.TextLog.columns(text=texts, level=levels),
        )
