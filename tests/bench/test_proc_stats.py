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


def test_cpu_time_grows_with_work_and_a_childs_descendants_and_command_line_are_found():
    import subprocess
    import sys
    import time

    from pdqik.bench.proc_stats import command_line, cpu_seconds, descendants

    before = cpu_seconds(os.getpid())
    end = time.process_time() + 0.1
    while time.process_time() < end:
        pass
    assert cpu_seconds(os.getpid()) >= before + 0.05
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        assert child.pid in descendants(os.getpid())
        assert command_line(child.pid)[1:3] == ["-c", "import time; time.sleep(30)"]
    finally:
        child.kill()
        child.wait()
    assert command_line(999_999_999) == []
    with pytest.raises(BenchError, match=r"cannot read /proc/999999999/stat"):
        cpu_seconds(999_999_999)


def test_the_machines_cpu_time_only_grows_and_differences_are_taken_field_by_field():
    from pdqik.bench.proc_stats import machine_cpu

    first = machine_cpu()
    later = machine_cpu()
    step = later.minus(first)
    assert min(step.busy_s, step.idle_s, step.steal_s) >= 0.0
    assert first.busy_s > 0 and first.idle_s >= 0
