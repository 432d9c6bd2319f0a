"""`pdq-bench ros2`: PoseStamped in to JointState out at 1 kHz through each ROS 2 face.

A real pdq-server (with --ros2-zenoh) and, for DDS, a real pdq-ros2 process; the benchmark is
the ROS 2 node: it sends PoseStamped targets paced on absolute deadlines (a 0.5 mm sway about the
paper's circle start, after 1 s of warm-up that is not counted), each with a unique stamp, and
takes the JointState whose header echoes that stamp: latency = its arrival - the send, both on
this host's wall clock. Lost = sent - answered (a target the server superseded by a newer one is
lost to ROS: ROS has no superseded list). Both faces run in the same invocation, one after the
other, against the same server; the server's own cost of its rmw_zenoh face per answer (in its
loop thread) comes from its stats.
"""

from __future__ import annotations

import argparse
import math
import random
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import zenoh

from pdqik.bench.figures import write_figures
from pdqik.bench.served import ServedRobot
from pdqik.common.clock import PeriodicSchedule, spin_ns_from_us
from pdqik.common.processes import stop_child
from pdqik.common.statistics import percentiles
from pdqik.proto.ros2 import cdr
from pdqik.proto.ros2.messages import RosTime
from pdqik.proto.ros2.names import RosNaming
from pdqik.proto.ros2.rmw_zenoh import AttachmentCounter, topic_key
from pdqik.server.core.robot import load_robot

DEFAULT_ROBOT = Path(__file__).resolve().parents[1] / "robots" / "paper3.toml"
START_M = (0.0198, 0.0, 0.1485)
SWAY_M = 0.0005
WARMUP_S = 1.0
_STAMP = struct.Struct("<iI")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of `pdq-bench ros2`."""
    p.add_argument("--robot", type=Path, default=DEFAULT_ROBOT, help="robot file (default paper3)")
    p.add_argument("--seconds", type=float, default=10.0, help="measured seconds per face (default 10)")
    p.add_argument("--rate", type=float, default=1000.0, help="targets per second, Hz (default 1000)")
    p.add_argument(
        "--face", choices=("dds", "zenoh", "both"), default="both", help="which face (default both)"
    )
    p.add_argument("--json", type=Path, default=None, metavar="PATH", help="write the figures here")


class Matcher:
    """Send times by stamp, and the latency of each JointState that echoes one (thread-safe enough:
    dict operations under the GIL)."""

    def __init__(self) -> None:
        self.sent: dict[tuple[int, int], int] = {}
        self.latencies_us: list[float] = []
        self.counting = False

    def arrived(self, stamp: tuple[int, int], now_ns: int) -> None:
        sent = self.sent.pop(stamp, None)
        if sent is not None and self.counting:
            self.latencies_us.append((now_ns - sent) / 1000.0)


def _stream(
    send: Callable[[RosTime, tuple[float, ...]], None], matcher: Matcher, rate: float, seconds: float
) -> int:
    """Sends warm-up then measured targets on absolute deadlines; returns how many were measured."""
    sched = PeriodicSchedule(rate)
    spin = spin_ns_from_us(200.0)
    measured, k, warm = 0, 0, round(WARMUP_S * rate)
    total = warm + round(seconds * rate)
    base = 1_900_000_000
    while k < total:
        sched.wait(spin, yield_gil=True)
        sched.advance(time.monotonic_ns())
        k += 1
        if k == warm + 1:
            matcher.sent.clear()
            matcher.counting = True
        stamp = RosTime(base + k // 1_000_000_000, k % 1_000_000_000)
        y = SWAY_M * math.sin(2 * math.pi * k / (2.0 * rate))
        matcher.sent[(stamp.sec, stamp.nanosec)] = time.time_ns()
        send(stamp, (START_M[0], y, START_M[2], 0.0, 0.0, 0.0, 1.0))
        measured += k > warm
    time.sleep(0.5)  # the last answers
    return measured


def _figures(matcher: Matcher, sent: int) -> dict:
    p = percentiles(matcher.latencies_us)
    answered = len(matcher.latencies_us)
    return {"sent": sent, "answered": answered, "lost": sent - answered, "latency_us": p.as_dict()}


def run_zenoh_face(server: ServedRobot, naming: RosNaming, domain: int, args: argparse.Namespace) -> dict:
    """The rmw_zenoh face: this process's own Zenoh session in rmw_zenoh's format."""
    matcher = Matcher()
    layout = cdr.pose_stamped_layout(naming.base_frame)
    session = server.session()
    try:

        def on_joints(sample: zenoh.Sample) -> None:
            matcher.arrived(_STAMP.unpack_from(sample.payload.to_bytes(), 4), time.time_ns())

        sub = session.declare_subscriber(topic_key(domain, naming.joint_states), on_joints)
        pub = session.declare_publisher(topic_key(domain, naming.target), express=True)
        counter = AttachmentCounter()
        deadline = time.monotonic() + 10.0
        while not pub.matching_status.matching and time.monotonic() < deadline:  # type: ignore[attr-defined]
            time.sleep(0.01)

        def send(stamp: RosTime, values: tuple[float, ...]) -> None:
            pub.put(layout.encode(stamp, values), attachment=counter.next(time.time_ns()))

        sent = _stream(send, matcher, args.rate, args.seconds)
        sub.undeclare()
    finally:
        session.close()
    return _figures(matcher, sent)


def run_dds_face(
    server: ServedRobot, naming: RosNaming, domain: int, args: argparse.Namespace, tmp: Path
) -> dict:
    """The DDS face: a pdq-ros2 process, and this process's own Cyclone participant."""
    from cyclonedds.core import Listener

    from pdqik.client.ros2 import dds_types as msg
    from pdqik.client.ros2.dds import Discovery, open_participant, reader, writer

    log = tmp / "bridge.log"
    env_cmd = [
        sys.executable,
        "-m",
        "pdqik.client.ros2.cli",
        "--robot-id",
        naming.robot_id,
        "--domain-id",
        str(domain),
    ]
    cmd = [
        *env_cmd,
        "--discovery",
        "localhost",
        "--mode",
        "client",
        "--connect",
        server.endpoint,
        "--tf-every",
        "10",
    ]
    with open(log, "wb") as out:
        bridge = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT)
        matcher = Matcher()
        try:
            domain_handle, dp = open_participant(domain, Discovery.LOCALHOST)

            def on_joints(dds_reader) -> None:
                now = time.time_ns()
                for s in dds_reader.take(N=64):
                    if isinstance(s, msg.JointState):
                        matcher.arrived((s.header.stamp.sec, s.header.stamp.nanosec), now)

            r = reader(dp, naming.joint_states, msg.JointState, Listener(on_data_available=on_joints))
            w = writer(dp, naming.target, msg.PoseStamped)
            deadline = time.monotonic() + 20.0
            while not w.get_publication_matched_status().current_count and time.monotonic() < deadline:
                time.sleep(0.02)
            time.sleep(1.0)  # the bridge's own server connection

            def send(stamp: RosTime, v: tuple[float, ...]) -> None:
                pose = msg.Pose(msg.Point(*v[:3]), msg.Quaternion(*v[3:]))
                w.write(msg.PoseStamped(msg.Header(msg.Time.of(stamp), naming.base_frame), pose))

            sent = _stream(send, matcher, args.rate, args.seconds)
            r.set_listener(None)
            del domain_handle
        finally:
            stop_child(bridge, 10.0)
    figures = _figures(matcher, sent)
    figures["bridge_log_tail"] = log.read_text(errors="replace")[-400:]
    return figures


def run_ros2(args: argparse.Namespace) -> dict:
    """Both faces against one server; returns every figure."""
    robot_id = load_robot(args.robot).robot_id
    naming = RosNaming.default(robot_id)
    domain = random.SystemRandom().randrange(100, 230)
    figures: dict = {"rate_hz": args.rate, "seconds": args.seconds, "domain_id": domain, "robot_id": robot_id}
    extra = ["--ros2-zenoh", "--ros2-domain-id", str(domain)]
    with (
        tempfile.TemporaryDirectory(prefix="pdq-bench-ros2-") as tmp,
        ServedRobot(args.robot, robot_id, extra) as server,
    ):
        server.wait_serving()
        if args.face in ("zenoh", "both"):
            figures["rmw_zenoh"] = run_zenoh_face(server, naming, domain, args)
        if args.face in ("dds", "both"):
            figures["dds"] = run_dds_face(server, naming, domain, args, Path(tmp))
        stats = server.stop()
    face = stats.get("robots", {}).get(robot_id, {}).get("ros2_zenoh", {})
    figures["server_face_publish_cost_us"] = face.get("publish_cost_us")
    figures["server_face_counts"] = {k: v for k, v in face.items() if k != "publish_cost_us"}
    return figures


def _print(fig: dict) -> None:
    print(f"pdq-bench ros2: {fig['robot_id']} at {fig['rate_hz']:g} Hz for {fig['seconds']:g} s per face")
    for name in ("rmw_zenoh", "dds"):
        if name in fig:
            f, lat = fig[name], fig[name]["latency_us"]
            print(
                f"  {name:9s} PoseStamped in -> JointState out: p50 {lat['p50']} us, p99 {lat['p99']} us, "
                f"max {lat['max']} us; sent {f['sent']}, answered {f['answered']}, lost {f['lost']}"
            )
    cost = fig.get("server_face_publish_cost_us") or {}
    print(
        f"  server loop's cost of the rmw_zenoh face per answer: p50 {cost.get('p50')} us, "
        f"p99 {cost.get('p99')} us"
    )


def run(args: argparse.Namespace) -> int:
    """Entry point of the sub-command."""
    fig = run_ros2(args)
    _print(fig)
    write_figures(args.json, fig)
    return 0
