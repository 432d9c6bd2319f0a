"""Measured figures of the viewer pipeline: ring write cost, logger throughput, a paced run.

    python -m pdqik.bench.viewer [--seconds 5] [--rate 1000] [--json PATH]

prints (and writes as JSON):

* ring write cost: FrameWriter.write over 100k writes, median/p99/max, ns (what the loop pays);
* logger throughput: frames/s the logger's batch path sends to a .rrd file for a 3-section and
  a 12-section robot, batches of 50 (20 Hz at 1 kHz), one process, no pacing;
* a paced run: a Viewer in mode "save" fed at ``--rate`` for ``--seconds`` from this process,
  with frames_recorded / frames_dropped.

For ``pdq-bench loop --compare-rerun`` the server itself records: run pdq-server with
``rerun_server_args(path)`` and read ``viewer_counts(stats)`` from its --stats-json.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from pdqik.server.core.robot import RobotModel, uniform_robot
from pdqik.server.viewer.frame_ring import Frame, FrameLayout, FrameRing
from pdqik.server.viewer.options import ViewerOptions
from pdqik.server.viewer.spec import LoggerSpec
from pdqik.server.viewer.viewer import Viewer, cable_count

WRITES = 100_000
LOGGER_FRAMES = 5_000
LOGGER_BATCH = 50
_POSE = (20.0, 0.0, 130.0, 1.0, 0.0, 0.0, 0.0)


def rerun_server_args(path: Path) -> list[str]:
    """pdq-server flags that record every frame to ``path`` (.rrd)."""
    return ["--rerun", "save", str(path)]


def viewer_counts(stats: dict) -> dict:
    """frames_recorded and frames_dropped from a server stats dict holding ``viewer`` stats."""
    v = stats.get("viewer") or {}
    return {"frames_recorded": v.get("frames_recorded", 0), "frames_dropped": v.get("frames_dropped", 0)}


def _config(robot: RobotModel, i: int) -> list[float]:
    a = 2.0 * math.pi * i / 4000.0
    return [v for s in range(robot.n_sections) for v in (0.8 + 0.1 * math.sin(a + s), a + s)]


def _pct(samples_ns: np.ndarray) -> dict:
    return {
        "p50_ns": float(np.percentile(samples_ns, 50)),
        "p99_ns": float(np.percentile(samples_ns, 99)),
        "max_ns": float(samples_ns.max()),
        "n": int(samples_ns.size),
    }


def measure_ring_writes(robot: RobotModel, writes: int = WRITES) -> dict:
    """FrameWriter.write cost, ns, over ``writes`` writes (the reader drains every 50)."""
    layout = FrameLayout(1024, robot.n_sections, cable_count(robot))
    with FrameRing.create(layout) as ring:
        w = ring.writer(0, robot.n_sections, cable_count(robot))
        config, cables = tuple(_config(robot, 1)), tuple(0.1 * j for j in range(cable_count(robot)))
        clock, out = time.perf_counter_ns, np.empty(writes, np.int64)
        for i in range(writes):
            t0 = clock()
            w.write(Frame(i + 1, i, i, 0, False, 40.0, 90.0, 0.01, 0.001, config, _POSE, _POSE, cables))
            out[i] = clock() - t0
            if i % 50 == 49:
                ring.read()
    return _pct(out)


def measure_logger_throughput(
    robot: RobotModel, frames: int = LOGGER_FRAMES, batch: int = LOGGER_BATCH
) -> dict:
    """Frames/s the logger's batch path (ring read, geometry, send_columns) sends to a file."""
    # Imported here: the other measurements (and pdq-bench loop, which uses this module's
    # helpers) keep Rerun out of their process.
    from pdqik.server.viewer.logger import FrameLogger

    layout = FrameLayout(2 * batch, robot.n_sections, cable_count(robot))
    with tempfile.TemporaryDirectory() as tmp, FrameRing.create(layout) as ring:
        path = Path(tmp) / "throughput.rrd"
        options = ViewerOptions(mode="save", path=path)
        logger = FrameLogger(LoggerSpec(ring.name, (robot,), options), ring)
        w = ring.writer(0, robot.n_sections, cable_count(robot))
        busy_s = 0.0
        for start in range(0, frames, batch):
            for i in range(start, min(frames, start + batch)):
                w.write(
                    Frame(
                        i + 1,
                        i,
                        1_000_000 * i,
                        0,
                        False,
                        40.0,
                        90.0,
                        0.01,
                        0.001,
                        _config(robot, i),
                        _POSE,
                        _POSE,
                        None,
                    )
                )
            t0 = time.perf_counter()
            logger.step()
            busy_s += time.perf_counter() - t0
        t0 = time.perf_counter()
        logger.close()
        busy_s += time.perf_counter() - t0
        size = path.stat().st_size
    return {
        "sections": robot.n_sections,
        "frames": frames,
        "batch": batch,
        "frames_per_s": frames / busy_s,
        "busy_s": busy_s,
        "rrd_bytes_per_frame": size / frames,
    }


def run_paced(
    robot: RobotModel, path: Path | None, seconds: float = 5.0, rate_hz: float = 1000.0, every: int = 1
) -> dict:
    """Feeds a Viewer in mode "save" (``path``; None = mode "off") at ``rate_hz`` for ``seconds``.

    The pacing sleeps to 300 us before each deadline and spins the rest, like the server loop.
    Returns frames_recorded, frames_dropped, the record() cost and the pacing lateness.
    """
    period_ns = round(1e9 / rate_hz)
    n = max(1, round(seconds * rate_hz))
    cost, late = np.empty(n, np.int64), np.empty(n, np.int64)
    clock = time.monotonic_ns
    options = ViewerOptions(mode="save", path=path, every=every) if path else ViewerOptions()
    config = _config(robot, 0)
    with Viewer.start([robot], options) as viewer:
        start = clock() + period_ns
        for i in range(n):
            deadline = start + i * period_ns
            left = deadline - clock()
            if left > 300_000:
                time.sleep((left - 300_000) / 1e9)
            while clock() < deadline:
                pass
            now = clock()
            late[i] = now - deadline
            viewer.record(
                0, Frame(i + 1, i, now, 0, False, 40.0, 90.0, 0.01, 0.001, config, _POSE, _POSE, None)
            )
            cost[i] = clock() - now
            config = _config(robot, i + 1)  # outside the timed call, as the solver's output is
        stats = viewer.close()
    return {
        "sections": robot.n_sections,
        "rate_hz": rate_hz,
        "seconds": seconds,
        "mode": options.mode,
        "frames_offered": n,
        "frames_recorded": stats["frames_recorded"],
        "frames_dropped": stats["frames_dropped"],
        "record_cost": _pct(cost),
        "lateness": _pct(late),
        "error": stats["error"],
    }


def _print_paced(r: dict) -> None:
    print(
        f"paced {r['rate_hz']:g} Hz x {r['seconds']:g} s, {r['sections']:2d} sections, "
        f"viewer {r['mode']:4s}: recorded {r['frames_recorded']}/{r['frames_offered']}, dropped "
        f"{r['frames_dropped']}, record() p50 {r['record_cost']['p50_ns'] / 1000:.2f} us "
        f"p99 {r['record_cost']['p99_ns'] / 1000:.2f} us, lateness p50 "
        f"{r['lateness']['p50_ns'] / 1000:.0f} us p99 {r['lateness']['p99_ns'] / 1000:.0f} us"
    )


def main(argv: list[str] | None = None) -> int:
    """Runs the three measurements and prints them."""
    p = argparse.ArgumentParser(
        prog="python -m pdqik.bench.viewer",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--seconds", type=float, default=5.0, help="paced run length, s")
    p.add_argument("--rate", type=float, default=1000.0, help="paced run frame rate, Hz")
    p.add_argument("--json", type=Path, default=None, metavar="PATH", help="write the results here")
    args = p.parse_args(argv)
    robots = [uniform_robot(3, robot_id="r3"), uniform_robot(12, robot_id="r12")]
    result: dict = {"ring_write": {}, "logger": {}, "paced": {}}
    for robot in robots:
        w = result["ring_write"][robot.n_sections] = measure_ring_writes(robot)
        print(
            f"ring write, {robot.n_sections:2d} sections: p50 {w['p50_ns'] / 1000:.2f} us, "
            f"p99 {w['p99_ns'] / 1000:.2f} us, max {w['max_ns'] / 1000:.1f} us ({w['n']} writes)"
        )
    for robot in robots:
        t = result["logger"][robot.n_sections] = measure_logger_throughput(robot)
        print(
            f"logger, {robot.n_sections:2d} sections: {t['frames_per_s']:.0f} frames/s "
            f"({t['rrd_bytes_per_frame']:.0f} B/frame in the .rrd)"
        )
    with tempfile.TemporaryDirectory() as tmp:
        for robot in robots:
            for mode in ("off", "save"):
                path = Path(tmp) / f"paced{robot.n_sections}.rrd" if mode == "save" else None
                r = result["paced"][f"{robot.n_sections}_{mode}"] = run_paced(
                    robot, path, args.seconds, args.rate
                )
                _print_paced(r)
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
