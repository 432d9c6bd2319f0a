"""The whole viewer pipeline: frames through the real logger process into a .rrd, read back."""

from __future__ import annotations

import math
import os
import time

import numpy as np
import pytest

from pdqik.proto.status import WireStatus
from pdqik.server.core.kinematics import backbone_points
from pdqik.server.core.robot import uniform_robot
from pdqik.server.core.tendons import cable_displacements_mm
from pdqik.server.viewer.errors import ViewerError
from pdqik.server.viewer.frame_ring import Frame
from pdqik.server.viewer.options import ViewerOptions
from pdqik.server.viewer.scene import section_colors
from pdqik.server.viewer.viewer import Viewer

from rrd_reading import Recording

FRAMES = 240
SAMPLES = 8


def _frame(k: int, i: int, n: int, cables: int | None) -> tuple:
    """Frame i of robot k: values that differ per frame, statuses that change now and then."""
    config = [v for s in range(n) for v in (0.2 + 0.003 * i + 0.1 * s, -1.0 + 0.01 * i + s)]
    status = WireStatus.DEADLINE_MISSED if i % 50 == 49 else WireStatus.OK
    target = (10.0 + i, -5.0, 150.0 - 0.1 * i, math.cos(0.01 * i), 0.0, math.sin(0.01 * i), 0.0)
    tip = (target[0] + 0.5, -5.0, target[2], 1.0, 0.0, 0.0, 0.0)
    cable_values = None if cables is None else [0.1 * i + j for j in range(cables)]
    return (
        2 * i + k + 1,
        2 * i + k,
        1_000_000 * i + 17 * k,
        int(status),
        status == WireStatus.DEADLINE_MISSED,
        30.0 + 0.25 * i + k,
        80.0 + 0.5 * i,
        0.001 * i,
        0.0001 * i,
        config,
        target,
        tip,
        cable_values,
    )


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, paper_robot):
    """Two robots (3 and 2 sections), FRAMES frames each, the first without cable values."""
    robots = [paper_robot, uniform_robot(2, robot_id="two", cables=4)]
    path = tmp_path_factory.mktemp("viewer") / "run.rrd"
    options = ViewerOptions(mode="save", path=path, samples_per_section=SAMPLES, batch_hz=50.0)
    with Viewer.start(robots, options) as viewer:
        accepted = [
            viewer.record(k, Frame(*_frame(k, i, r.n_sections, None if k == 0 else 8)))
            for i in range(FRAMES)
            for k, r in enumerate(robots)
        ]
        stats = viewer.close()
    return robots, Recording(path), stats, accepted


def test_every_frame_is_recorded_and_none_dropped(recorded):
    _robots, rec, stats, accepted = recorded
    assert all(accepted)
    assert stats["frames_recorded"] == 2 * FRAMES and stats["frames_dropped"] == 0
    assert stats["error"] is None
    assert len(rec.recordings) == 1 and len(rec.blueprints) == 1
    assert stats["logger_priority"] in ("SCHED_IDLE", "nice 19")  # "low" where IDLE is refused


def test_entity_paths(recorded):
    robots, rec, _stats, _ = recorded
    for robot in robots:
        p = f"/robots/{robot.robot_id}"
        for leaf in (
            "",
            "/backbone",
            "/section_frames",
            "/target",
            "/tip",
            "/tip_trail",
            "/cables_mm",
            "/timing/solve_us",
            "/timing/receive_to_publish_us",
            "/error/tip_mm",
            "/error/orientation_rad",
            "/health/status",
            "/health/deadline_misses",
            "/events",
            "/geometry",
        ):
            assert p + leaf in rec.entity_paths, p + leaf
    assert "/" in rec.entity_paths  # view coordinates
    assert rec.static("/", "ViewCoordinates:xyz")


def test_backbone_points_per_section(recorded):
    robots, rec, _stats, _ = recorded
    for k, robot in enumerate(robots):
        col = rec.column(f"/robots/{robot.robot_id}/backbone", "LineStrips3D:strips")
        assert len(col.values) == FRAMES
        for i in (0, 77, FRAMES - 1):
            strips = np.array(col.values[i])
            assert strips.shape == (robot.n_sections, SAMPLES + 1, 3)
            want = backbone_points(robot, _frame(k, i, robot.n_sections, None)[9], SAMPLES)
            np.testing.assert_allclose(strips, want, atol=1e-4)  # float32 on the wire
        colors = rec.static(f"/robots/{robot.robot_id}/backbone", "LineStrips3D:colors")[0]
        want_rgba = [int.from_bytes(bytes([*c, 255]), "big") for c in section_colors(robot.n_sections)]
        assert colors == want_rgba


def test_times_are_monotonic_and_those_written(recorded):
    robots, rec, _stats, _ = recorded
    for k, robot in enumerate(robots):
        col = rec.column(f"/robots/{robot.robot_id}/timing/solve_us", "Scalars:scalars")
        assert col.answers.tolist() == [2 * i + k + 1 for i in range(FRAMES)]
        assert col.ticks.tolist() == [2 * i + k for i in range(FRAMES)]
        assert col.times_ns.tolist() == [1_000_000 * i + 17 * k for i in range(FRAMES)]
        assert np.all(np.diff(col.ticks) > 0) and np.all(np.diff(col.times_ns) > 0)


@pytest.mark.parametrize(
    "entity, index",
    [
        ("timing/solve_us", 5),
        ("timing/receive_to_publish_us", 6),
        ("error/tip_mm", 7),
        ("error/orientation_rad", 8),
        ("health/status", 3),
    ],
)
def test_time_series_hold_exactly_the_values_written(recorded, entity, index):
    robots, rec, _stats, _ = recorded
    for k, robot in enumerate(robots):
        col = rec.column(f"/robots/{robot.robot_id}/{entity}", "Scalars:scalars")
        want = [float(_frame(k, i, robot.n_sections, None)[index]) for i in range(FRAMES)]
        assert [v[0] for v in col.values] == want


def test_deadline_misses_are_a_running_count(recorded):
    _robots, rec, _stats, _ = recorded
    col = rec.column("/robots/paper3/health/deadline_misses", "Scalars:scalars")
    want = np.cumsum([i % 50 == 49 for i in range(FRAMES)])
    assert [v[0] for v in col.values] == want.astype(float).tolist()


def test_cables_written_or_computed_from_the_tendon_model(recorded):
    robots, rec, _stats, _ = recorded
    given = rec.column("/robots/two/cables_mm", "Scalars:scalars")
    assert given.values[10] == [1.0 + j for j in range(8)]
    computed = rec.column("/robots/paper3/cables_mm", "Scalars:scalars")
    config = _frame(0, 10, 3, None)[9]
    want = [v for row in cable_displacements_mm(robots[0], config) for v in row]
    np.testing.assert_allclose(computed.values[10], want, atol=1e-12)


def test_poses_as_transforms(recorded):
    _robots, rec, _stats, _ = recorded
    tr = rec.column("/robots/paper3/target", "Transform3D:translation")
    quat = rec.column("/robots/paper3/target", "Transform3D:quaternion")
    target = _frame(0, 33, 3, None)[10]
    np.testing.assert_allclose(tr.values[33][0], target[:3], rtol=1e-6)
    np.testing.assert_allclose(quat.values[33][0], [*target[4:], target[3]], atol=1e-6)  # xyzw
    trail = rec.column("/robots/paper3/tip_trail", "LineStrips3D:strips")
    assert trail.values and len(trail.values[-1][0]) == FRAMES  # every tip, fewer than trail_frames


def test_status_changes_are_text_log_entries(recorded):
    _robots, rec, _stats, _ = recorded
    col = rec.column("/robots/paper3/events", "TextLog:text")
    levels = rec.column("/robots/paper3/events", "TextLog:level")
    misses = [i for i in range(FRAMES) if i % 50 == 49]
    assert len(col.values) == 1 + 2 * len(misses)  # start, then into and out of each miss
    assert col.values[0] == ["paper3: start -> OK (answer 1, tick 0)"]
    assert col.values[1] == [
        f"paper3: OK -> DEADLINE_MISSED (answer {2 * misses[0] + 1}, tick {2 * misses[0]})"
    ]
    assert levels.values[1] == ["WARN"]


def test_every_nth_frame(tmp_path):
    robot = uniform_robot(2)
    options = ViewerOptions(mode="save", path=tmp_path / "every.rrd", every=4)
    with Viewer.start([robot], options) as viewer:
        kept = [viewer.record(0, Frame(*_frame(0, i, 2, None))) for i in range(20)]
        stats = viewer.close()
    assert kept == [i % 4 == 0 for i in range(20)]
    assert stats["frames_recorded"] == 5 and stats["frames_skipped"] == 15
    col = Recording(tmp_path / "every.rrd").column("/robots/uniform2/timing/solve_us", "Scalars:scalars")
    assert col.ticks.tolist() == [2 * i for i in range(0, 20, 4)]


def test_a_logger_that_falls_behind_costs_drops_not_waits(tmp_path):
    robot = uniform_robot(2)
    # A 4-frame ring read every 2 s: 50 frames written at once overrun it.
    options = ViewerOptions(mode="save", path=tmp_path / "drops.rrd", ring_frames=4, batch_hz=0.5)
    with Viewer.start([robot], options) as viewer:
        time.sleep(0.5)  # the logger's first (empty) read is done; its next is 2 s after it
        t0 = time.monotonic()
        accepted = [viewer.record(0, Frame(*_frame(0, i, 2, None))) for i in range(50)]
        writing_s = time.monotonic() - t0
        dropped = viewer.frames_dropped
        stats = viewer.close()
    assert writing_s < 0.5, f"50 records took {writing_s:.3f} s: record() waited"
    assert sum(accepted) + dropped == 50 and dropped >= 40
    assert stats["frames_recorded"] == sum(accepted) and stats["frames_dropped"] == dropped
    notes = Recording(tmp_path / "drops.rrd").column("/viewer/events", "TextLog:text")
    assert notes.values and f"({dropped} in all)" in notes.values[-1][0]


def test_a_logger_at_normal_priority_when_asked(tmp_path):
    options = ViewerOptions(mode="save", path=tmp_path / "n.rrd", logger_priority="normal")
    with Viewer.start([uniform_robot(2)], options) as viewer:
        assert viewer.logger_priority == f"nice {os.getpriority(os.PRIO_PROCESS, 0)}"


def test_robot_index_out_of_range(tmp_path):
    options = ViewerOptions(mode="save", path=tmp_path / "r.rrd")
    with (
        Viewer.start([uniform_robot(2)], options) as viewer,
        pytest.raises(ViewerError, match=r"robot_index = 1, allowed 0\.\.0"),
    ):
        viewer.record(1, Frame(*_frame(0, 0, 2, None)))


def test_off_starts_nothing():
    viewer = Viewer.start([uniform_robot(2)], ViewerOptions())
    assert not viewer.enabled and viewer.writers == ()
    assert viewer.record(0, Frame(*_frame(0, 0, 2, None))) is False
    assert viewer.close()["frames_recorded"] == 0


def test_a_sink_that_cannot_open_fails_start_with_the_reason(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    with pytest.raises(ViewerError, match=r"did not start.*a_file"):
        Viewer.start(
            [uniform_robot(2)], ViewerOptions(mode="save", path=blocker / "x.rrd", startup_timeout_s=60.0)
        )


def test_start_needs_a_robot():
    with pytest.raises(ViewerError, match="no robot"):
        Viewer.start([], ViewerOptions(mode="save", path="x.rrd"))


def test_beside_busy_processes_of_normal_priority_the_logger_starts_runs_idle_and_closes(tmp_path):
    import subprocess
    import sys

    # one busy process per CPU this test may use, at normal priority: a CPU hog (at SCHED_IDLE from
    # its first instruction the logger never got the CPU to import Rerun, and never started; left
    # at SCHED_IDLE at close, it never finished the recording within the close timeout)
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in os.sched_getaffinity(0)]
    try:
        options = ViewerOptions(mode="save", path=tmp_path / "hog.rrd")
        with Viewer.start([uniform_robot(2)], options) as viewer:
            assert viewer.logger_priority in ("SCHED_IDLE", "nice 19")  # lowered once ready
            accepted = [viewer.record(0, Frame(*_frame(0, i, 2, None))) for i in range(100)]
            stats = viewer.close(timeout_s=30.0)
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait(timeout=10.0)
    assert all(accepted)
    assert stats["frames_recorded"] + stats["frames_dropped"] == 100  # every frame accounted for
    if stats["logger_priority_restored"]:  # allowed to raise it (CAP_SYS_NICE): it finished
        assert stats["frames_recorded"] == 100 and stats["error"] is None


def test_frames_a_killed_logger_never_sent_count_as_dropped(tmp_path):
    # read every 2 s, closed with no time to finish: the logger is killed before it sends them
    options = ViewerOptions(mode="save", path=tmp_path / "killed.rrd", batch_hz=0.5)
    with Viewer.start([uniform_robot(2)], options) as viewer:
        time.sleep(0.5)  # the logger's first (empty) read is done; its next is 2 s after it
        accepted = [viewer.record(0, Frame(*_frame(0, i, 2, None))) for i in range(20)]
        stats = viewer.close(timeout_s=0.0)
    assert all(accepted)
    assert stats["error"] == "the logger did not report its end within 0 s"
    assert stats["frames_unsent_at_close"] == 20 - stats["frames_recorded"]
    assert stats["frames_recorded"] + stats["frames_dropped"] == 20
