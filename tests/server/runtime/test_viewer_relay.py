"""The server loop feeding the live viewer, in this process: one frame per target answered with a
Solution (EXPIRED included), stamped with the server's answer sequence, the loop's tick and the
Solution's send time; no Rerun in the loop's process."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest
import zenoh

from pdqik.proto.codec import decode_solution, encode_target
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.server.core.robot import uniform_robot
from pdqik.server.runtime.gc_monitor import GcMonitor
from pdqik.server.runtime.loop import ServerLoop
from pdqik.server.runtime.options import ServerOptions
from pdqik.server.runtime.service import RobotService
from pdqik.server.runtime.viewer_relay import attach_viewer
from pdqik.server.viewer.errors import ViewerError
from pdqik.server.viewer.options import ViewerOptions
from pdqik.server.viewer.viewer import Viewer

from loopback import connecting_session, drain, free_port, listening_session, wait_for
from rrd_reading import Recording

TARGETS = 20
#: The longest the sender waits for an answer, s (a loaded or pinned machine's stall, not a pace).
ANSWER_WAIT_S = 30.0
#: A bound on the loop's ticks (its ticks do not pace the sender: the answers do).
MAX_TICKS = 600_000


@pytest.fixture
def served(paper_robot):
    port = free_port()
    server, client = listening_session(port), connecting_session(port)
    options = ServerOptions(warmup_solves=5, log_every_s=0.0, deadline_us=2e6)
    gc_monitor = GcMonitor()
    service = RobotService(server, paper_robot, options, gc_monitor)
    service.warm_up()
    solutions = client.declare_subscriber(service.keys.solution, zenoh.handlers.FifoChannel(4096))
    publisher = client.declare_publisher(service.keys.target)
    assert wait_for(lambda: publisher.matching_status.matching, 5.0)
    assert wait_for(lambda: service._pub_solution.matching_status.matching, 5.0)
    yield ServerLoop([service], options, gc_monitor), service, publisher, solutions
    client.close()
    server.close()


STALE_S = 5.0  # a target stamped this long ago is past the fixture's 2 s deadline: EXPIRED


def _send_paced(publisher, service, loop) -> None:
    """TARGETS targets, each sent once the one before it is answered (so each is answered on its
    own, ticks apart, however slowly the machine runs), one stamped STALE_S ago, one bad payload,
    then a pair of client c1 and one of client c2 sent back to back; then stops the loop once every
    target is accounted for (bounded: ANSWER_WAIT_S per wait)."""
    counters = service.responder.counters
    for seq in range(1, TARGETS + 1):
        publisher.put(
            encode_target("paper3", seq, Pose((19.8, 0.1 * seq, 148.5)), time.monotonic_ns(), client_id="c1")
        )
        wait_for(lambda seq=seq: counters().answered >= seq, ANSWER_WAIT_S, 0.001)
    stale_ns = time.monotonic_ns() - int(STALE_S * 1e9)
    publisher.put(encode_target("paper3", TARGETS + 1, Pose((19.8, 0.0, 148.5)), stale_ns, client_id="c1"))
    wait_for(lambda: counters().answered >= TARGETS + 1, ANSWER_WAIT_S, 0.001)
    publisher.put(b"\xff")  # rejected: an ErrorReply, no frame
    for seq in (TARGETS + 2, TARGETS + 3):  # the first is likely superseded: no frame for it
        publisher.put(
            encode_target("paper3", seq, Pose((19.8, 0.0, 148.5)), time.monotonic_ns(), client_id="c1")
        )
    publisher.put(encode_target("paper3", 1, Pose((19.8, 0.0, 148.5)), time.monotonic_ns(), client_id="c2"))
    # 20 paced + the stale one + the pair + c2's, each answered or superseded
    wait_for(lambda: counters().answered + counters().superseded >= TARGETS + 4, ANSWER_WAIT_S, 0.001)
    loop.request_stop()


def test_every_answered_target_is_one_frame_with_its_own_answer_number_at_the_loops_tick(served, tmp_path):
    loop, service, publisher, solutions = served
    rrd = tmp_path / "feed.rrd"
    viewer = Viewer.start([service.robot], ViewerOptions(mode="save", path=rrd))
    try:
        assert attach_viewer(viewer, [service], loop) == 1
        sender = threading.Thread(target=_send_paced, args=(publisher, service, loop), daemon=True)
        sender.start()
        loop.run(max_ticks=MAX_TICKS)
        sender.join(timeout=ANSWER_WAIT_S)
    finally:
        stats = viewer.close()
    answers = [decode_solution(s.payload.to_bytes()) for s in drain(solutions, 1.0)]
    counters = service.responder.counters()
    assert counters.rejected == 1 and counters.answered == len(answers) >= TARGETS + 2
    (stale,) = [a for a in answers if a.client_id == "c1" and a.sequence == TARGETS + 1]
    assert stale.status == WireStatus.EXPIRED  # answered, not solved: a frame too
    assert counters.expired == [a.status for a in answers].count(WireStatus.EXPIRED) >= 1
    assert stats["frames_recorded"] == counters.answered and stats["frames_dropped"] == 0
    col = Recording(rrd).column("/robots/paper3/timing/solve_us", "Scalars:scalars")
    assert col.times_ns.tolist() == [s.server_send_time_ns for s in answers]
    assert [v[0] for v in col.values] == [s.solve_time_us for s in answers]
    # each frame its own value of the answer timeline, in answer order, however many share a tick
    assert col.answers.tolist() == list(range(1, len(answers) + 1))
    status = Recording(rrd).column("/robots/paper3/health/status", "Scalars:scalars")
    assert [int(v[0]) for v in status.values] == [int(a.status) for a in answers]  # EXPIRED among them
    ticks = col.ticks
    # Each paced target is answered ticks after the one before (the first may come before the first tick, 0).
    assert ticks[0] >= 0 and ticks[-1] <= loop.tick and np.all(np.diff(ticks[:TARGETS]) > 0)
    target = Recording(rrd).column("/robots/paper3/target", "Transform3D:translation")
    fifth = answers[4].sequence  # of the paced ones
    np.testing.assert_allclose(target.values[4][0], (19.8, 0.1 * fifth, 148.5), rtol=1e-6)


def test_attach_checks_the_robots_and_does_nothing_when_off(served, tmp_path):
    loop, service, *_ = served
    assert attach_viewer(Viewer.start([service.robot], ViewerOptions()), [service], loop) == 0
    assert service.responder.on_answer is None
    options = ViewerOptions(mode="save", path=tmp_path / "other.rrd")
    with (
        Viewer.start([uniform_robot(2)], options) as other,
        pytest.raises(
            ViewerError,
            match=r"started for robots \['uniform2'\], the loop "
            r"serves \['paper3'\]",
        ),
    ):
        attach_viewer(other, [service], loop)
    assert service.responder.on_answer is None


def test_the_recording_process_never_imports_rerun(tmp_path):
    script = tmp_path / "record.py"
    script.write_text(
        textwrap.dedent(f"""
        import sys
        import pdqik.server.runtime.app
        from pdqik.server.core.robot import uniform_robot
        from pdqik.server.viewer.frame_ring import Frame
        from pdqik.server.viewer.viewer import Viewer
        from pdqik.server.viewer.options import ViewerOptions

        if __name__ == "__main__":
            pose = (10.0, 0.0, 100.0, 1.0, 0.0, 0.0, 0.0)
            options = ViewerOptions(mode="save", path={str(tmp_path / "r.rrd")!r})
            with Viewer.start([uniform_robot(2)], options) as viewer:
                ok = viewer.record(0, Frame(1, 1, 1000, 0, False, 1.0, 2.0, 0.0, 0.0, [0.1] * 4, pose, pose))
                stats = viewer.close()
            print(ok, stats["frames_recorded"], "rerun" in sys.modules)
    """)
    )
    done = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=120, check=False
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["True", "1", "False"]
