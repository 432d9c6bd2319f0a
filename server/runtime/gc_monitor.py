"""Garbage-collector control for the loop: freeze after warm-up, collect only when idle, and
record every collection so that a deadline miss it caused is told apart from the others.

A CPython collection of the young generation costs tens of microseconds, a full one
of the start-up heap milliseconds; either inside the 1 ms loop turns into a deadline miss. After warm-up
the server moves every live object into the permanent generation (``gc.freeze``) and
disables automatic collection; the loop then calls ``collect_if_idle`` when no robot
has a fresh target, where a pause cannot hurt. The gc callback runs for any
collection, including ones some library starts, so ``last_end_ns`` is always right.
"""

from __future__ import annotations

import gc
import time

#: Seconds between idle collections (cheap once the heap is frozen; nothing to gain
#: from running them at the loop rate).
IDLE_COLLECT_INTERVAL_S = 1.0


class GcMonitor:
    """Counts collections and remembers when the last one ended.

    Use as a context manager (or install/uninstall) so the callback is removed again.

    Attributes:
        collections: Collections seen since install.
        total_ns: Time spent in them, ns.
        last_end_ns: time.monotonic_ns() when the last one ended (0 = none yet).
        running: True while a collection is in progress.
        frozen_objects: Objects moved to the permanent generation by freeze().
    """

    def __init__(self) -> None:
        self.collections = 0
        self.total_ns = 0
        self.last_end_ns = 0
        self.running = False
        self.frozen_objects = 0
        self._start_ns = 0
        self._next_idle_ns = 0
        self._was_enabled = gc.isenabled()

    def _callback(self, phase: str, _info: dict) -> None:
        now = time.monotonic_ns()
        if phase == "start":
            self.running = True
            self._start_ns = now
        else:
            self.running = False
            self.collections += 1
            self.total_ns += now - self._start_ns
            self.last_end_ns = now

    def install(self) -> GcMonitor:
        """Registers the gc callback."""
        if self._callback not in gc.callbacks:
            gc.callbacks.append(self._callback)
        return self

    def uninstall(self) -> None:
        """Removes the callback and restores automatic collection as it was."""
        if self._callback in gc.callbacks:
            gc.callbacks.remove(self._callback)
        if self._was_enabled:
            gc.enable()

    def __enter__(self) -> GcMonitor:
        return self.install()

    def __exit__(self, *_exc: object) -> None:
        self.uninstall()

    def freeze(self) -> None:
        """Collects everything once, freezes the survivors and disables automatic collection."""
        gc.collect()
        gc.freeze()
        self.frozen_objects = gc.get_freeze_count()
        gc.disable()

    def ran_since(self, start_ns: int) -> bool:
        """True when a collection ran (or runs) after ``start_ns`` (monotonic ns)."""
        return self.running or self.last_end_ns >= start_ns

    def collect_if_idle(self, now_ns: int) -> bool:
        """Runs a full collection at most once per IDLE_COLLECT_INTERVAL_S.

        Call only when no robot has a fresh target. With the start-up heap frozen a
        full pass only scans what was allocated since, a few us here. Returns True
        when it collected.
        """
        if now_ns < self._next_idle_ns:
            return False
        self._next_idle_ns = now_ns + int(IDLE_COLLECT_INTERVAL_S * 1e9)
        gc.collect()
        return True
