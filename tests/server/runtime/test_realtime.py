"""Optional affinity and SCHED_FIFO: granted or reported, never raised."""

from __future__ import annotations

import os

import pytest

from pdqik.server.runtime.realtime import apply_realtime

pytestmark = pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="Linux only")


@pytest.fixture
def restore_affinity():
    before = os.sched_getaffinity(0)
    yield before
    os.sched_setaffinity(0, before)


def test_nothing_asked_changes_nothing(restore_affinity):
    report = apply_realtime()
    assert report.cpus == tuple(sorted(restore_affinity))
    assert report.summary().endswith("SCHED_OTHER") and report.as_dict()["fifo_granted"] is False


def test_pinning_to_an_allowed_cpu_is_granted(restore_affinity):
    cpu = min(restore_affinity)
    report = apply_realtime((cpu,))
    assert report.cpus == (cpu,) and report.affinity_error == ""


def test_an_impossible_cpu_and_priority_are_reported_not_raised(restore_affinity):
    report = apply_realtime((100_000,), fifo_priority=1000)
    assert report.affinity_error and report.cpus == tuple(sorted(restore_affinity))
    assert not report.fifo_granted and "1000" in report.fifo_error
    assert "refused" in report.summary()
