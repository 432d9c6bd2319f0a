"""The path device: plays a sequence of tip poses (one of the paper's paths), one per tick."""

from __future__ import annotations

import numpy as np

from pdqik.client.errors import ClientOptionsError
from pdqik.client.haptic.devices.model import MM_PER_M, DeviceInfo, DeviceState, HapticDevice


class PathDevice(HapticDevice):
    """Plays poses (x_mm, y_mm, z_mm, qw, qx, qy, qz), one per tick, once or looping: an
    absolute source without actuators."""

    info = DeviceInfo(name="path", workspace_radius_m=0.0, absolute=True)

    def __init__(self, poses: np.ndarray, rate_hz: float, loop: bool = False) -> None:
        super().__init__()
        if poses.ndim != 2 or poses.shape[1] != 7 or len(poses) == 0:
            raise ClientOptionsError(f"path poses must have shape (P, 7), P > 0, got {poses.shape}")
        self._rate, self._loop = rate_hz, loop
        self._states = [
            DeviceState(
                (float(p[0]) / MM_PER_M, float(p[1]) / MM_PER_M, float(p[2]) / MM_PER_M),
                (float(p[3]), float(p[4]), float(p[5]), float(p[6])),
            )
            for p in poses
        ]

    @classmethod
    def paper_path(
        cls, name: str, total_length_mm: float, rate_hz: float, speed_mm_s: float, loop: bool = False
    ) -> PathDevice:
        """One of the paper's paths for a robot of total length L, played at speed_mm_s."""
        from pdqik.common.target_paths import make_path  # numpy only: no casadi on the client side

        step = speed_mm_s / rate_hz
        return cls(make_path(name, total_length_mm, step_mm=step).poses(), rate_hz, loop)

    def __len__(self) -> int:
        return len(self._states)

    def read(self, t_s: float) -> DeviceState | None:
        k = int(t_s * self._rate)
        if k >= len(self._states):
            if not self._loop:
                return None
            k %= len(self._states)
        return self._states[k]
