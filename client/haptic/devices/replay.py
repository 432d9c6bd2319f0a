"""The replay device: tip poses from a file, at the file's own time stamps.

CSV with a header line, or JSON Lines (``.jsonl``/``.ndjson``), with the fields REPLAY_FIELDS:
t_s (s from the start, not decreasing), x_mm, y_mm, z_mm (base frame), qw, qx, qy, qz.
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
from pdqik.proto.pose import Pose

REPLAY_FIELDS = ("t_s", "x_mm", "y_mm", "z_mm", "qw", "qx", "qy", "qz")


class ReplayDevice(HapticDevice):
    """Poses from a file with its own time stamps: an absolute source without actuators."""

    info = DeviceInfo(name="replay", workspace_radius_m=0.0, absolute=True)

    def __init__(self, path: Path) -> None:
        super().__init__()
        rows = _read_replay(path)
        self._t = np.array([r[0] for r in rows])
        if np.any(np.diff(self._t) < 0):
            raise DeviceError(
                f"{path}: t_s must not decrease (row {int(np.argmax(np.diff(self._t) < 0)) + 2})"
            )
        self._states = [state_of_pose(Pose.from_sequence(r[1:])) for r in rows]

    def read(self, t_s: float) -> DeviceState | None:
        if t_s > self._t[-1]:
            return None
        k = int(np.searchsorted(self._t, t_s, side="right")) - 1
        return self._states[max(k, 0)]


def _read_replay(path: Path) -> list[list[float]]:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise DeviceError(f"cannot read replay file {str(path)!r}: {exc.strerror}") from exc
    if path.suffix in (".jsonl", ".ndjson"):
        try:
            records = [json.loads(line) for line in text.splitlines() if line.strip()]
        except json.JSONDecodeError as exc:
            raise DeviceError(f"{path}: line {exc.lineno} is not JSON: {exc.msg}") from None
    else:
        records = list(csv.DictReader(text.splitlines()))
    rows = []
    for i, rec in enumerate(records):
        try:
            row = [float(rec[f]) for f in REPLAY_FIELDS]
        except (KeyError, TypeError, ValueError):
            raise DeviceError(
                f"{path}: record {i + 1} needs the numeric fields {', '.join(REPLAY_FIELDS)}, got {rec!r}"
            ) from None
        if not all(math.isfinite(v) for v in row):
            raise DeviceError(f"{path}: record {i + 1} has a non-finite value: {row}")
        rows.append(row)
    if not rows:
        raise DeviceError(f"{path}: no poses; write a header line and at least one record")
    return rows
