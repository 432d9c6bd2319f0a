"""`pdq-bench link`: pdq-haptic over a link with delay and jitter, the figures of issue 26.

    pdq-bench link --delay-ms D --jitter-ms J [--seconds 10] [--seed N] [--json PATH]

pdq-server serves the paper's robot on a free loopback port; a DelayLink (pdqik.common.delay_link)
forwards a second free port to it, delaying every chunk by D ms ± J ms in each direction (order
kept); pdq-haptic, in client mode connected to the link, plays the paper's circle at 1 kHz for
--seconds (after its approach of the first pose). An observer session connected to the server
directly (not through the link) takes every Target and Solution of the run: the tip commanded by
each answered target against the tip the robot was sent for it is the tracking error.

Printed (and written with --json): the link asked for and measured (one-way delay and jitter,
each direction), the round trip p50/p99, answered, EXPIRED (count and % of answered), stale
ticks without force (count and % of ticks), the approach time (or pdq-haptic's failure and its
message), the tip tracking error p50/p99/max (mm, answers after the approach, every status: an
EXPIRED answer is the configuration the robot holds), and the server's counters and target ages.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import zenoh

from pdqik.bench.errors import BenchError, BenchOptionsError
from pdqik.bench.figures import percentiles, write_figures
from pdqik.bench.served import ServedRobot
from pdqik.common.delay_link import DelayLink
from pdqik.common.link_shape import LinkError, add_link_arguments, link_shape_from_args
from pdqik.proto.codec import decode_target
from pdqik.proto.errors import ProtocolError
from pdqik.proto.messages import decode_solution
from pdqik.proto.status import WireStatus
from pdqik.proto.transport import TransportOptions, open_from_options

DEFAULT_ROBOT = Path(__file__).resolve().parents[1] / "robots" / "paper3.toml"
#: Samples the observer's channels hold (they are drained every OBSERVE_POLL_S).
OBSERVE_CAPACITY = 1 << 16
OBSERVE_POLL_S = 0.05
#: pdq-haptic's start, approach and drain besides --seconds, s, at most.
HAPTIC_EXTRA_S = 90.0


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of `pdq-bench link`."""
    add_link_arguments(p, prefix="", required=True)
    p.add_argument("--seconds", type=float, default=10.0, help="pdq-haptic's run after its approach, s")
    p.add_argument("--robot", type=Path, default=DEFAULT_ROBOT, help="robot file (default paper3)")
    p.add_argument(
        "--haptic-arg",
        action="append",
        default=[],
        metavar="ARG",
        help="extra pdq-haptic argument, repeatable (e.g. --haptic-arg=--stale-ms=100)",
    )
    p.add_argument(
        "--server-arg", action="append", default=[], metavar="ARG", help="extra pdq-server argument"
    )
    p.add_argument("--json", type=Path, default=None, metavar="PATH", help="write the figures here")


class Observer:
    """Every Target and Solution on the robot's keys, from a session of its own connected to the
    server directly (FIFO channels, drained from the calling thread: no Python runs on Zenoh's
    threads)."""

    def __init__(self, served: ServedRobot) -> None:
        self.session = open_from_options(TransportOptions(role="client", connect=(served.endpoint,)))
        fifo = zenoh.handlers.FifoChannel
        self._subs = (
            self.session.declare_subscriber(served.keys.target, fifo(OBSERVE_CAPACITY)),
            self.session.declare_subscriber(served.keys.solution, fifo(OBSERVE_CAPACITY)),
        )
        self.targets: list[bytes] = []
        self.solutions: list[bytes] = []

    def drain(self) -> None:
        """Takes what arrived since the last call."""
        for sub, out in zip(self._subs, (self.targets, self.solutions), strict=True):
            sample = sub.try_recv()
            while sample is not None:
                out.append(sample.payload.to_bytes())
                sample = sub.try_recv()

    def close(self) -> None:
        """Drains once more and closes the session."""
        self.drain()
        self.session.close()


def tracking_errors_mm(targets: list[bytes], solutions: list[bytes]) -> tuple[list[float], int]:
    """|commanded tip - tip sent| of every answer (mm) to a target sent after the approach, and
    how many of those answers had no target seen by the observer.

    The approach streams the device's first pose until the robot settles there; the loop's own
    targets begin with the first target whose pose differs from it.
    """
    commanded: dict[tuple[str, int], tuple[float, float, float]] = {}
    first_pose: tuple[float, float, float] | None = None
    loop_from: int | None = None  # the first sequence of the loop
    for data in targets:
        try:
            t = decode_target(data)
        except ProtocolError:
            continue
        position = t.pose.position_mm
        first_pose = first_pose or position
        if loop_from is None and position != first_pose:
            loop_from = t.sequence
        if loop_from is not None:
            commanded[(t.client_id, t.sequence)] = position
    errors, unmatched = [], 0
    for data in solutions:
        s = decode_solution(data)
        want = commanded.get((s.client_id, s.sequence))
        if want is not None:
            errors.append(math.dist(want, (s.x_mm, s.y_mm, s.z_mm)))
        elif loop_from is not None and s.sequence >= loop_from:
            unmatched += 1
    return errors, unmatched


def _start_haptic(
    args: argparse.Namespace, endpoint: str, robot_id: str, folder: Path
) -> tuple[subprocess.Popen, Path, Path]:
    """Starts pdq-haptic through the link; returns it, where its --json goes and its log."""
    out, log = folder / "haptic.json", folder / "haptic.log"
    cmd = [sys.executable, "-m", "pdqik.client.haptic.cli", "--robot-id", robot_id]
    cmd += ["--mode", "client", "--connect", endpoint, "--seconds", f"{args.seconds:g}", "--loop-path"]
    cmd += ["--quiet", "--json", str(out), *args.haptic_arg]
    with open(log, "wb") as f:
        return subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT), out, log


def _failure(text: str) -> str:
    """pdq-haptic's error line (what it logged at ERROR), else the end of its output."""
    errors = [line for line in text.splitlines() if " ERROR " in line]
    return errors[-1].split(" ERROR ", 1)[1] if errors else text[-500:]


def run_link(args: argparse.Namespace) -> dict:
    """Runs the server, the link, the observer and pdq-haptic; returns every figure."""
    from pdqik.server.core.robot import load_robot  # the robot file only: no solver is built here

    try:
        shape = link_shape_from_args(args, prefix="")
    except LinkError as exc:
        raise BenchOptionsError(str(exc)) from None
    if shape is None or not args.seconds > 0:
        raise BenchOptionsError(f"--seconds {args.seconds:g}: allowed > 0")
    robot_id = load_robot(args.robot).robot_id
    with (
        tempfile.TemporaryDirectory(prefix="pdq-bench-link-") as tmp,
        ServedRobot(args.robot, robot_id, list(args.server_arg)) as served,
    ):
        folder = Path(tmp)
        served.wait_serving()
        with DelayLink(served.endpoint, shape) as link:
            observer = Observer(served)
            try:
                proc, out, log = _start_haptic(args, link.endpoint, robot_id, folder)
                deadline = time.monotonic() + args.seconds + HAPTIC_EXTRA_S
                while proc.poll() is None and time.monotonic() < deadline:
                    observer.drain()
                    time.sleep(OBSERVE_POLL_S)
                if proc.poll() is None:
                    proc.kill()
                    proc.wait(5.0)
            finally:
                observer.close()
            link_stats = link.stats()
        stats = served.stop()
        haptic = json.loads(out.read_text()) if out.exists() else None
        output = log.read_text(errors="replace")
    errors, unmatched = tracking_errors_mm(observer.targets, observer.solutions)
    robot = (stats.get("robots") or {}).get(robot_id, {})
    fig = {
        "link": link_stats,
        "seconds": args.seconds,
        "haptic_exit_code": proc.returncode,
        "haptic": haptic,
        "failure": None if proc.returncode == 0 else _failure(output),
        "tracking_error_mm": _mm(errors),
        "tracking_unmatched": unmatched,
        "statuses": _statuses(observer.solutions),
        "server": {
            "counters": robot.get("counters", {}),
            "age_at_publish_us": robot.get("age_at_publish_us", {}),
            "receive_to_publish_us": robot.get("receive_to_publish_us", {}),
        },
    }
    fig["targets_met"] = targets_met(fig)
    return fig


#: Issue 26's done criteria: at most this share of the answers EXPIRED, of the ticks stale.
MAX_EXPIRED_SHARE = 0.01
MAX_STALE_SHARE = 0.01


def targets_met(fig: dict) -> dict[str, bool]:
    """Issue 26's criteria: the approach settled; <= 1 % of answers EXPIRED; <= 1 % of ticks
    without force for staleness."""
    h = fig["haptic"]
    if h is None:
        return {"approach_settled": False, "expired_share": False, "stale_share": False}
    return {
        "approach_settled": True,
        "expired_share": h["expired"] <= MAX_EXPIRED_SHARE * max(1, h["answered"]),
        "stale_share": h["stale_ticks"] <= MAX_STALE_SHARE * max(1, h["ticks"]),
    }


def _mm(errors: list[float]) -> dict:
    p = percentiles(np.asarray(errors) * 1000.0)  # the helper speaks us: mm * 1000 keeps 3 places
    return {k: (v / 1000.0 if v is not None and k != "count" else v) for k, v in p.items() if k != "p999"}


def _statuses(solutions: list[bytes]) -> dict[str, int]:
    counts: dict[str, int] = {}
    for data in solutions:
        name = WireStatus(decode_solution(data).status).name
        counts[name] = counts.get(name, 0) + 1
    return counts


def _print(fig: dict) -> None:
    link, h = fig["link"], fig["haptic"]
    up, down = link["up"]["delay_ms"], link["down"]["delay_ms"]
    print(
        f"pdq-bench link: {link['delay_ms']:g} ms ± {link['jitter_ms']:g} ms one way, pdq-haptic in "
        f"client mode through the link, {fig['seconds']:g} s of the circle"
    )
    for name, d in (("up (client -> server)", up), ("down (server -> client)", down)):
        if d["mean"] is not None:
            print(
                f"  link {name}: one-way delay mean {d['mean']:.2f} ms, jitter (std) {d['std']:.2f} ms, "
                f"p50 {d['p50']:.2f} ms, p99 {d['p99']:.2f} ms, max {d['max']:.2f} ms"
            )
    if h is None:
        print(f"  pdq-haptic FAILED (exit {fig['haptic_exit_code']}): {fig['failure']}")
    else:
        rt = h["round_trip_us"]
        answered = max(1, h["answered"])
        print(
            f"  approach {h['approach_s']:.2f} s; round trip p50 {rt['p50'] / 1000:.1f} ms, p99 "
            f"{rt['p99'] / 1000:.1f} ms; answered {h['answered']} of {h['sent']}; EXPIRED {h['expired']} "
            f"({100 * h['expired'] / answered:.1f} %); stale ticks without force {h['stale_ticks']} of "
            f"{h['ticks']} ({100 * h['stale_ticks'] / max(1, h['ticks']):.1f} %)"
        )
    e = fig["tracking_error_mm"]
    if e["count"]:
        print(
            f"  tip tracking error (commanded - reached): p50 {e['p50']:.3f} mm, p99 {e['p99']:.3f} mm, "
            f"max {e['max']:.3f} mm over {e['count']} answers"
        )
    c, age = fig["server"]["counters"], fig["server"]["age_at_publish_us"]
    print(
        f"  server: received {c.get('received', 0)}, answered {c.get('answered', 0)}, expired "
        f"{c.get('expired', 0)}, missed {c.get('missed', 0)}; target age at publish p50 "
        f"{(age.get('p50') or 0) / 1000:.1f} ms, p99 {(age.get('p99') or 0) / 1000:.1f} ms; statuses "
        + ", ".join(f"{k} {v}" for k, v in sorted(fig["statuses"].items()))
    )
    met = fig["targets_met"]
    print("  issue 26 targets: " + ", ".join(f"{k} {'met' if v else 'NOT met'}" for k, v in met.items()))


def run(args: argparse.Namespace) -> int:
    """Entry point of the sub-command: 0 when issue 26's targets are met, else 1 (the figures
    are printed either way)."""
    fig = run_link(args)
    if fig["haptic"] is None and fig["haptic_exit_code"] == 0:
        raise BenchError("pdq-haptic exited 0 but wrote no figures")
    _print(fig)
    write_figures(args.json, fig)
    return 0 if all(fig["targets_met"].values()) else 1
