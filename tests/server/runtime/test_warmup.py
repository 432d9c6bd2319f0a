"""The warm-up runs the answer path and leaves nothing behind (the responder resets after it)."""

from __future__ import annotations

from pdqik.server.core.solver import IkSolver
from pdqik.server.core.tracker import Tracker
from pdqik.server.runtime.gc_monitor import GcMonitor
from pdqik.server.runtime.responder import Responder
from pdqik.server.runtime.warmup import warm_up


def test_warm_up_answers_through_every_path_publishing_nothing(paper_robot):
    published: list[bytes] = []
    r = Responder(
        paper_robot,
        Tracker(IkSolver(paper_robot)),
        deadline_ns=10**9,
        publish_solution=published.append,
        publish_error=published.append,
        gc_monitor=GcMonitor(),
    )
    warm_up(r, 10)
    c = r.counters()
    assert published == [] and (c.received, c.answered, c.rejected) == (12, 11, 1)
    assert r.publish_solution == published.append  # restored
