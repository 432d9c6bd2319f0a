"""The garbage-collector monitor: it sees collections, freezes, and puts everything back."""

from __future__ import annotations

import gc
import time

from pdqik.server.runtime.gc_monitor import IDLE_COLLECT_INTERVAL_S, GcMonitor


def test_counts_collections_and_knows_when_the_last_one_ended():
    with GcMonitor() as monitor:
        before = time.monotonic_ns()
        assert not monitor.ran_since(before)
        gc.collect(0)
        assert monitor.collections >= 1 and monitor.total_ns > 0
        assert monitor.ran_since(before) and not monitor.running
    assert monitor._callback not in gc.callbacks


def test_freeze_disables_collection_until_uninstall():
    was_enabled = gc.isenabled()
    monitor = GcMonitor().install()
    try:
        monitor.freeze()
        assert not gc.isenabled() and monitor.frozen_objects > 0
    finally:
        monitor.uninstall()
        gc.unfreeze()
    assert gc.isenabled() == was_enabled


def test_idle_collection_runs_at_most_once_per_interval():
    with GcMonitor() as monitor:
        now = time.monotonic_ns()
        assert monitor.collect_if_idle(now)
        assert not monitor.collect_if_idle(now + 1)
        assert monitor.collect_if_idle(now + int(IDLE_COLLECT_INTERVAL_S * 1e9))
