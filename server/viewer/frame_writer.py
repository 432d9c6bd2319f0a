"""The producer side of the frame ring: ``FrameWriter`` writes one robot's frames into it.

The server loop calls ``FrameWriter.write`` once per answered target; it never waits: when the
reader has fallen a whole ring behind, the frame is dropped, counted in the ring's shared header,
and ``write`` returns False. Get a writer from ``FrameRing.writer`` (frame_ring holds the layout
and the ring itself).

Writing costs one ``struct.pack_into`` of the whole record (a Struct precompiled per
robot) and one call into the compiled ring, no numpy call: see ``python -m
pdqik.bench.viewer`` for the figures.
"""

from __future__ import annotations

import ctypes
import struct

from pdqik.server.viewer.errors import ViewerError
from pdqik.server.viewer.frame_ring import _I64, _OFF_DROPPED, POSE_VALUES, Frame, FrameRing


class FrameWriter:
    """Writes one robot's frames into a ring; never blocks, never waits, never raises when full."""

    __slots__ = (
        "_anchor",
        "_n_cables",
        "_n_config",
        "_nan_cables",
        "_rec",
        "_rec_ptr",
        "_ring",
        "_robot",
        "_struct",
        "_write",
    )

    def __init__(self, ring: FrameRing, robot_index: int, n_sections: int, n_cables: int) -> None:
        lay = ring.layout
        if not 0 <= robot_index < 2**31:
            raise ViewerError(f"robot_index = {robot_index}, allowed 0..{2**31 - 1}")
        if not 1 <= n_sections <= lay.max_sections or not 0 <= n_cables <= lay.max_cables:
            raise ViewerError(
                f"robot {robot_index} has {n_sections} sections and {n_cables} cables; this ring "
                f"holds 1..{lay.max_sections} sections and 0..{lay.max_cables} cables: create "
                "the ring with a layout for the largest robot"
            )
        self._ring = ring
        self._robot = robot_index
        self._n_config, self._n_cables = 2 * n_sections, n_cables
        pad_config = 16 * (lay.max_sections - n_sections)
        pad_cables = 8 * (lay.max_cables - n_cables)
        # The stamp (first field) is written separately, after everything else.
        self._struct = struct.Struct(
            f"<6q4d{2 * n_sections}d{pad_config}x{2 * POSE_VALUES}d{n_cables}d{pad_cables}x"
        )
        self._nan_cables = (float("nan"),) * n_cables
        # the record is packed here, then copied into its slot and published by the C side
        self._rec = bytearray(lay.dtype.itemsize)
        self._anchor = ctypes.c_char.from_buffer(self._rec)
        self._rec_ptr = ctypes.addressof(self._anchor)
        self._write = ring._lib.pdq_ring_write

    def write(self, frame: Frame) -> bool:
        """Publishes one frame; returns False (and counts a drop) when the ring is full.

        Raises:
            ViewerError: a sequence has the wrong length or a value is not a number.
        """
        ring = self._ring
        (
            answer,
            tick,
            clock_ns,
            status,
            missed,
            solve_us,
            r2p_us,
            tip_err,
            ori_err,
            config,
            target_pose,
            achieved_pose,
            cables_mm,
        ) = frame
        try:
            self._struct.pack_into(
                self._rec,
                8,
                answer,
                tick,
                clock_ns,
                self._robot,
                status,
                missed,
                solve_us,
                r2p_us,
                tip_err,
                ori_err,
                *config,
                *target_pose,
                *achieved_pose,
                *(self._nan_cables if cables_mm is None else cables_mm),
            )
        except struct.error as exc:
            raise self._shape_error(config, target_pose, achieved_pose, cables_mm) from exc
        if self._write(ring._state_ptr, self._rec_ptr) < 0:  # full: dropped and counted, never waited for
            ring._dropped += 1
            _I64.pack_into(ring._buf, _OFF_DROPPED, ring._dropped)
            return False
        return True

    def _shape_error(self, config, target_pose, achieved_pose, cables_mm) -> ViewerError:
        got = (
            len(config),
            len(target_pose),
            len(achieved_pose),
            self._n_cables if cables_mm is None else len(cables_mm),
        )
        want = (self._n_config, POSE_VALUES, POSE_VALUES, self._n_cables)
        return ViewerError(
            f"frame of robot {self._robot}: got (config, target_pose, achieved_pose, cables_mm) "
            f"lengths {got}, expected {want}, and numbers only; pass 2 values per section, "
            "7-value poses (x, y, z mm, qw, qx, qy, qz) and one displacement per cable (mm)"
        )
