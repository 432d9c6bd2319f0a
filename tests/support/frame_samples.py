"""Numbered sample frames for the frame ring's tests: every field derived from the frame's
number, so that a test can tell which frame it read back."""

from __future__ import annotations

from pdqik.server.viewer.frame_ring import Frame

#: The target pose of every sample frame (x, y, z mm, qw, qx, qy, qz).
POSE = (1.0, 2.0, 3.0, 1.0, 0.0, 0.0, 0.0)


def write_frame(writer, i: int, n_sections: int = 2, cables=None) -> bool:
    """Writes sample frame ``i`` (answer i + 1, tick i, ...) with ``writer``; its result."""
    config = [0.01 * i + k for k in range(2 * n_sections)]
    return writer.write(
        Frame(
            i + 1,
            i,
            1000 * i,
            i % 3,
            i % 2 == 0,
            1.5 * i,
            2.5 * i,
            0.1 * i,
            0.01 * i,
            config,
            POSE,
            (i, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0),
            cables,
        )
    )
