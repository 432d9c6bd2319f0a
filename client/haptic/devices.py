"""Haptic-device back-ends behind one small interface.

A real haptic SDK is one more class: read the pose (`read_pose`), apply the force (`write_force`).

    path        plays one of the paper's paths (the demo's default)
    replay      poses from a CSV or JSON Lines file, at its own time stamps
    spacemouse  a 3Dconnexion SpaceMouse (optional extra: pip install '.[spacemouse]' in the pdqik checkout)
    null        holds the straight robot's tip pose
"""

from __future__ import annotations

import csv
import json
import math
from abc import ABC, abstractmethod
from pathlib import Path

import numpy as np

from pdqik.client.errors import ClientError, ClientOptionsError
from pdqik.proto.pose import QUATERNION_NORM_TOLERANCE, Pose

BACKENDS = ("path", "replay", "spacemouse", "null")
REPLAY_FIELDS = ("t_s", "x_mm", "y_mm", "z_mm", "qw", "qx", "qy", "qz")


class DeviceError(ClientError):
    """A device back-end cannot start (missing package, unreadable file, no device)."""


class HapticDevice(ABC):
    """One haptic device: where the hand is, and the force to render."""

    name = "device"

    @abstractmethod
    def read_pose(self, t_s: float) -> Pose | None:
        """The commanded tip pose at t_s seconds since start, or None when the device has finished."""

    def write_force(self, force_n: tuple[float, float, float]) -> None:
        """Renders the force, N (base frame). Devices without actuators ignore it."""
        self.last_force_n = force_n

    def close(self) -> None:  # noqa: B027 - a device that holds nothing needs no close
        """Releases the device (nothing by default)."""


class NullDevice(HapticDevice):
    """Holds one pose (default: the straight robot's tip)."""

    name = "null"

    def __init__(self, pose: Pose) -> None:
        self._pose = pose

    def read_pose(self, t_s: float) -> Pose | None:
        return self._pose


class PathDevice(HapticDevice):
    """Plays a sequence of poses, one per tick, once (or looping)."""

    name = "path"

    def __init__(self, poses: np.ndarray, rate_hz: float, loop: bool = False) -> None:
        if poses.ndim != 2 or poses.shape[1] != 7 or len(poses) == 0:
            raise ClientOptionsError(f"path poses must have shape (P, 7), P > 0, got {poses.shape}")
        self._poses, self._rate, self._loop = np.ascontiguousarray(poses), rate_hz, loop

    @classmethod
    def paper_path(
        cls, name: str, total_length_mm: float, rate_hz: float, speed_mm_s: float, loop: bool = False
    ) -> PathDevice:
        """One of the paper's paths for a robot of total length L, played at speed_mm_s."""
        from pdqik.common.target_paths import make_path  # numpy only: no casadi on the client side

        step = speed_mm_s / rate_hz
        return cls(make_path(name, total_length_mm, step_mm=step).poses(), rate_hz, loop)

    def __len__(self) -> int:
        return len(self._poses)

    def read_pose(self, t_s: float) -> Pose | None:
        k = int(t_s * self._rate)
        if k >= len(self._poses):
            if not self._loop:
                return None
            k %= len(self._poses)
        return Pose.from_sequence(self._poses[k].tolist())


class ReplayDevice(HapticDevice):
    """Poses from a file with its own time stamps (README, "Replay files"; docs/examples/replay.csv).

    CSV with a header line naming REPLAY_FIELDS (in any order; more columns are ignored), or JSON
    Lines (``.jsonl``, ``.ndjson``: one object with those keys per line); lines starting with ``#``
    are comments. ``t_s`` (s from the start, never decreasing) stamps each pose, which is held
    until the next record's stamp; the replay ends after the last one. Positions in mm, the
    orientation a unit quaternion (qw, qx, qy, qz).
    """

    name = "replay"

    def __init__(self, path: Path) -> None:
        rows = _read_replay(path)
        self._t = np.array([r[0] for r in rows])
        if np.any(np.diff(self._t) < 0):
            k = int(np.argmax(np.diff(self._t) < 0)) + 2
            raise DeviceError(
                f"{path}: t_s must not decrease, record {k} has t_s = {self._t[k - 1]:g} after "
                f"{self._t[k - 2]:g}; sort the records by time"
            )
        self._poses = [Pose.from_sequence(r[1:]) for r in rows]

    def read_pose(self, t_s: float) -> Pose | None:
        if t_s > self._t[-1]:
            return None
        k = int(np.searchsorted(self._t, t_s, side="right")) - 1
        return self._poses[max(k, 0)]


def _replay_records(path: Path) -> list[dict]:
    """The records of a replay file, comments and blank lines left out."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise DeviceError(f"cannot read replay file {str(path)!r}: {exc.strerror}") from exc
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if path.suffix not in (".jsonl", ".ndjson"):
        return list(csv.DictReader(lines))
    records = []
    for i, line in enumerate(lines):
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError as exc:
            raise DeviceError(
                f"{path}: record {i + 1} is not JSON ({exc.msg}): {line[:80]!r}; write one object "
                f"per line with the fields {', '.join(REPLAY_FIELDS)}"
            ) from None
    return records


def _read_replay(path: Path) -> list[list[float]]:
    rows = []
    for i, rec in enumerate(_replay_records(path)):
        try:
            row = [float(rec[f]) for f in REPLAY_FIELDS]
        except (KeyError, TypeError, ValueError):
            raise DeviceError(
                f"{path}: record {i + 1} needs the numeric fields {', '.join(REPLAY_FIELDS)}, got {rec!r}"
            ) from None
        if not all(math.isfinite(v) for v in row):
            raise DeviceError(f"{path}: record {i + 1} has a non-finite value: {row}")
        norm = math.sqrt(sum(q * q for q in row[4:]))
        if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
            raise DeviceError(
                f"{path}: record {i + 1} has a quaternion (qw, qx, qy, qz) of norm {norm:.6g}, allowed "
                f"1 +- {QUATERNION_NORM_TOLERANCE:g}; write a unit quaternion (1, 0, 0, 0: tip along Z)"
            )
        rows.append(row)
    if not rows:
        raise DeviceError(f"{path}: no poses; write a header line and at least one record")
    return rows


class SpaceMouseDevice(HapticDevice):
    """A 3Dconnexion SpaceMouse as a velocity device: deflection moves the commanded tip.

    It has no actuators, so the force is only reported. Needs the optional `pyspacemouse` package
    and the device's HID access; untested without the hardware.
    """

    name = "spacemouse"

    def __init__(self, start: Pose, speed_mm_s: float = 20.0, workspace_radius_mm: float = 100.0) -> None:
        try:
            import pyspacemouse  # optional extra
        except ImportError:
            raise DeviceError(
                "the spacemouse back-end needs the optional package pyspacemouse: "
                "pip install '.[spacemouse]' (in the pdqik checkout)"
            ) from None
        if not pyspacemouse.open():
            raise DeviceError(
                "no SpaceMouse found (pyspacemouse.open() failed); plug it in or pick another --device"
            )
        self._mouse = pyspacemouse
        self._pos = np.array(start.position_mm, dtype=float)
        self._origin = self._pos.copy()
        self._orient = start.orientation_wxyz
        self._speed, self._radius, self._last_t = speed_mm_s, workspace_radius_mm, 0.0

    def read_pose(self, t_s: float) -> Pose | None:
        state = self._mouse.read()
        dt, self._last_t = max(0.0, t_s - self._last_t), t_s
        self._pos += self._speed * dt * np.array([state.x, state.y, state.z])
        offset = self._pos - self._origin
        n = float(np.linalg.norm(offset))
        if n > self._radius:  # keep the command inside a sphere around the start
            self._pos = self._origin + offset * (self._radius / n)
        return Pose(tuple(self._pos.tolist()), self._orient)

    def close(self) -> None:
        self._mouse.close()
