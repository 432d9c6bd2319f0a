"""Resident memory, descriptors and threads of a process, from /proc."""

from __future__ import annotations

import os
import threading

import pytest

from pdqik.bench.errors import BenchError
from pdqik.bench.proc_stats import sample


def test_this_process_has_memory_descriptors_and_one_more_thread_while_one_runs():
    before = sample(os.getpid())
    assert before.rss_kb > 1000 and before.fds >= 3 and before.threads >= 1
    stop = threading.Event()
    t = threading.Thread(target=stop.wait)
    t.start()
    try:
        assert sample(os.getpid()).threads == before.threads + 1
    finally:
        stop.set()
        t.join()
    r, w = os.pipe()
    try:
        assert sample(os.getpid()).fds == before.fds + 2
    finally:
        os.close(r)
        os.close(w)
    assert before.as_dict()["rss_mb"] == pytest.approx(before.rss_kb / 1024.0)


def test_a_process_that_does_not_exist_is_a_named_error():
    with pytest.raises(BenchError, match=r"cannot read /proc/999999999"):
        sample(999_999_999)
