"""The frame ring's writer: every field read back, NaN for cables not passed, wrong lengths
refused with a clear error, and a full ring's frames dropped and counted, never waited for."""

from __future__ import annotations

import numpy as np
import pytest

from pdqik.server.viewer.errors import ViewerError
from pdqik.server.viewer.frame_ring import Frame

from frame_samples import POSE, write_frame


def test_frames_read_back_field_by_field(ring):
    w = ring.writer(1, 2, 4)
    assert write_frame(w, 5, cables=[1.0, 2.0, 3.0, 4.0])
    (f,) = ring.read()
    assert (f["answer"], f["tick"], f["clock_ns"], f["robot"], f["status"], f["deadline_missed"]) == (
        6,
        5,
        5000,
        1,
        2,
        0,
    )
    assert (f["solve_us"], f["receive_to_publish_us"]) == (7.5, 12.5)
    assert f["config"][:2].tolist() == [[0.05, 1.05], [2.05, 3.05]]
    assert f["target_pose"].tolist() == list(POSE)
    assert f["achieved_pose"][0] == 5.0
    assert f["cables_mm"][:4].tolist() == [1.0, 2.0, 3.0, 4.0]


def test_missing_cables_are_nan(ring):
    write_frame(ring.writer(0, 2, 4), 1)
    assert np.isnan(ring.read()[0]["cables_mm"][:4]).all()


def test_wrong_lengths_raise_a_clear_error(ring):
    w = ring.writer(0, 2, 4)
    with pytest.raises(ViewerError, match=r"expected \(4, 7, 7, 4\)"):
        w.write(Frame(1, 0, 0, 0, False, 0.0, 0.0, 0.0, 0.0, [0.0] * 3, POSE, POSE, None))
    with pytest.raises(ViewerError, match="sections"):
        ring.writer(0, 4, 0)


def test_full_ring_drops_and_counts_without_blocking(ring):
    w = ring.writer(0, 2, 0)
    results = [write_frame(w, i) for i in range(20)]
    assert results == [True] * 8 + [False] * 12
    assert ring.frames_dropped == 12 and ring.frames_written == 8
    assert ring.read()["tick"].tolist() == list(range(8))
    assert write_frame(w, 99) and ring.read()["tick"].tolist() == [99]
