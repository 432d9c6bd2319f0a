"""The shared-memory frame ring: layout, wrap-around, batches, attaching, two processes."""

from __future__ import annotations

import multiprocessing
import time

import numpy as np
import pytest

from pdqik.server.viewer.errors import ViewerError
from pdqik.server.viewer.frame_ring import FrameLayout, FrameRing, frame_dtype

from frame_samples import write_frame


def test_layout_rejects_values_out_of_range():
    for bad in ({"capacity": 1}, {"max_sections": 0}, {"max_cables": -1}, {"capacity": 2.5}):
        kwargs = {"capacity": 8, "max_sections": 3, "max_cables": 6, **bad}
        with pytest.raises(ViewerError, match="allowed an integer"):
            FrameLayout(**kwargs)


def test_record_dtype_is_packed_and_holds_every_field():
    dt = frame_dtype(3, 6)
    assert dt["config"].shape == (3, 2) and dt["cables_mm"].shape == (6,)
    assert dt.itemsize == 8 * (11 + 6 + 7 + 7 + 6)
    for name in (
        "answer",
        "tick",
        "clock_ns",
        "robot",
        "status",
        "deadline_missed",
        "solve_us",
        "receive_to_publish_us",
        "tip_error_mm",
        "orientation_error_rad",
        "target_pose",
        "achieved_pose",
    ):
        assert name in dt.names


def test_wraps_around_many_times_in_order(ring):
    w = ring.writer(0, 2, 0)
    seen = []
    for i in range(100):
        assert write_frame(w, i)
        if i % 5 == 4:
            seen += ring.read()["tick"].tolist()
    assert seen == list(range(100))
    assert ring.frames_written == ring.frames_read == 100 and ring.frames_dropped == 0


def test_reader_takes_everything_available_as_one_batch(ring):
    w = ring.writer(0, 2, 0)
    for i in range(6):
        write_frame(w, i)
    assert ring.read(max_frames=2)["tick"].tolist() == [0, 1]
    batch = ring.read()
    assert isinstance(batch, np.ndarray) and batch["tick"].tolist() == [2, 3, 4, 5]
    assert len(ring.read()) == 0


def test_a_batch_is_a_copy(ring):
    w = ring.writer(0, 2, 0)
    for i in range(8):
        write_frame(w, i)
    batch = ring.read()
    for i in range(8, 16):
        write_frame(w, i)
    assert batch["tick"].tolist() == list(range(8))


def test_attach_sees_the_same_counters(ring):
    w = ring.writer(0, 2, 0)
    for i in range(10):
        write_frame(w, i)
    other = FrameRing.attach(ring.name)
    try:
        assert other.layout == ring.layout
        assert other.frames_written == 8 and other.frames_dropped == 2
        assert other.read()["tick"].tolist() == list(range(8))
        other.mark_done(8)
        assert ring.frames_read == 8 and ring.frames_done == 8
    finally:
        other.close()


def test_attach_to_a_missing_ring_fails_clearly():
    with pytest.raises(ViewerError, match="cannot attach"):
        FrameRing.attach("pdqik_no_such_ring")


def _consume(name: str, expected: int, out) -> None:
    """Child: reads until ``expected`` frames arrived (bounded by 20 s and 100k reads)."""
    ring = FrameRing.attach(name)
    ticks, deadline = [], time.monotonic() + 20.0
    for _ in range(100_000):
        batch = ring.read()
        ticks += batch["tick"].tolist()
        ring.mark_done(len(batch))
        if len(ticks) >= expected or time.monotonic() > deadline:
            break
        time.sleep(0.001)
    out.send(ticks)
    ring.close()


def test_cross_process_round_trip():
    ring = FrameRing.create(FrameLayout(capacity=64, max_sections=2, max_cables=0))
    ctx = multiprocessing.get_context("spawn")
    here, there = ctx.Pipe(duplex=False)
    child = ctx.Process(target=_consume, args=(ring.name, 500, there))
    child.start()
    try:
        w = ring.writer(0, 2, 0)
        written, deadline = [], time.monotonic() + 20.0
        for _ in range(100_000):  # retry dropped frames so that all 500 cross
            if len(written) == 500 or time.monotonic() > deadline:
                break
            if write_frame(w, len(written)):
                written.append(len(written))
            else:
                time.sleep(0.0005)
        assert here.poll(30.0), "the consumer process did not report"
        assert here.recv() == list(range(500))
        child.join(10.0)
        assert ring.frames_done == 500
    finally:
        if child.is_alive():
            child.kill()
        ring.close()


def test_a_ring_larger_than_the_free_shared_memory_is_refused_before_it_is_touched(monkeypatch):
    import os as os_module

    class SmallShm:  # what os.statvfs says of a docker container's default 64 MB /dev/shm
        f_bavail, f_frsize = 16_384, 4096

    monkeypatch.setattr(os_module, "statvfs", lambda _path: SmallShm())
    layout = FrameLayout(1 << 20, 12, 36)  # ~700 MB
    with pytest.raises(ViewerError, match=r"needs .* MB of shared memory but /dev/shm has 67.1 MB"):
        FrameRing.create(layout)
