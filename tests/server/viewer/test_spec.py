"""The logger's CPU priority: lowered once ready, given back when the loop has ended."""

from __future__ import annotations

import os
import subprocess
import sys

from pdqik.server.viewer.spec import describe_priority, restore_priority

IDLE_CHILD = (
    "import os, sys, time\n"
    "os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))\n"
    "print('idle', flush=True)\n"
    "time.sleep(30)\n"
)


def _may_raise_priority() -> bool:
    """CAP_SYS_NICE (root here) or an RLIMIT_NICE that allows nice 0 (20 - limit <= 0)."""
    import resource

    soft, _hard = resource.getrlimit(resource.RLIMIT_NICE)
    return os.geteuid() == 0 or soft == resource.RLIM_INFINITY or soft >= 20


def test_restore_priority_gives_an_idle_process_normal_priority_or_says_it_could_not():
    child = subprocess.Popen([sys.executable, "-c", IDLE_CHILD], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout is not None and child.stdout.readline().strip() == "idle"
        assert describe_priority(child.pid) == "SCHED_IDLE"
        restored = restore_priority(child.pid)
        assert restored is _may_raise_priority()
        assert describe_priority(child.pid) == ("nice 0" if restored else "SCHED_IDLE")
    finally:
        child.kill()
        child.wait(timeout=10.0)


def test_restore_priority_of_a_process_that_is_gone_is_nothing_to_do():
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait(timeout=30.0)
    assert restore_priority(child.pid) is True
