"""The replay device: tip poses from a file, at the file's own time stamps (README, "Replay
files"; docs/examples/replay.csv).

CSV with a header line naming REPLAY_FIELDS (in any order; more columns are ignored), or JSON
Lines (``.jsonl``, ``.ndjson``: one object with those keys per line); lines starting with ``#``
are comments. ``t_s`` (s from the start, never decreasing) stamps each pose, which is held until
the next record's stamp; the replay ends after the last one. Positions in mm (base frame), the
orientation a unit quaternion (qw, qx, qy, qz).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from pdqik.client.haptic.devices.model import (
    DeviceError,
    DeviceInfo,
    DeviceState,
    HapticDevice,
    state_of_pose,
)
from pdqik.proto.pose import QUATERNION_NORM_TOLERANCE, Pose

REPLAY_FIELDS = ("t_s", "x_mm", "y_mm", "z_mm", "qw", "qx", "qy", "qz")


class ReplayDevice(HapticDevice):
    """Poses from a file with its own time stamps: an absolute source without actuators."""

    info = DeviceInfo(name="replay", workspace_radius_m=0.0, absolute=True)

    def __init__(self, path: Path) -> None:
        super().__init__()
        rows = _read_replay(path)
        self._t = np.array([r[0] for r in rows])
        if np.any(np.diff(self._t) < 0):
            k = int(np.argmax(np.diff(self._t) < 0)) + 2
            raise DeviceError(
                f"{path}: t_s must not decrease, record {k} has t_s = {self._t[k - 1]:g} after "
                f"{self._t[k - 2]:g}; sort the records by time"
            )
        self._states = [state_of_pose(Pose.from_sequence(r[1:])) for r in rows]

    def read(self, t_s: float) -> DeviceState | None:
        if t_s > self._t[-1]:
            return None
        k = int(np.searchsorted(self._t, t_s, side="right")) - 1
        return self._states[max(k, 0)]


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
