"""`pdq-haptic`: a networked haptic-device client for a pdqik server.

Connects to one robot, asks the server for its geometry, then runs the device loop at --rate:
each tick reads the device pose, publishes it as a target, takes the newest solution and renders
the virtual-spring force (k times the gap between the reached and the commanded tip, saturated).
Each answer is judged by the age of its target on this client's clock: an answer to a target
older than --stale-ms renders no force, nor does any while the server is gone, and after any
such gap the force ramps back in from 0 to full scale over --ramp-ms (default 250 ms), so a
resumed stream never steps the force. Prints a live line, a whole-run summary at exit, and
writes --json PATH.
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
from dataclasses import asdict
from pathlib import Path

from pdqik.client.connection import DEFAULT_APPROACH_TIMEOUT_S, ClientOptions, RobotClient
from pdqik.client.errors import ClientError, ClientOptionsError
from pdqik.client.haptic.devices import (
    BACKENDS,
    HapticDevice,
    NullDevice,
    PathDevice,
    ReplayDevice,
    SpaceMouseDevice,
)
from pdqik.client.haptic.force import SpringLaw
from pdqik.client.haptic.loop import HapticLoop, HapticSettings, HapticSummary
from pdqik.common.cli import EXIT_FAILURE, EXIT_OK, add_standard_arguments, configure_logging
from pdqik.proto.errors import ProtocolError
from pdqik.proto.pose import Pose
from pdqik.proto.transport import add_zenoh_arguments, options_from_args
from pdqik.proto.zenoh_logging import init_zenoh_logging

PROGRAM = "pdq-haptic"
_log = logging.getLogger("pdqik.client")


def build_parser() -> argparse.ArgumentParser:
    """Flags of `pdq-haptic`."""
    p = argparse.ArgumentParser(
        prog=PROGRAM, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_standard_arguments(p)
    p.add_argument("--robot-id", default="paper3", help="robot to steer (default: paper3)")
    p.add_argument(
        "--device",
        choices=BACKENDS,
        default="path",
        help="device back-end: path plays a paper path, replay a file, spacemouse a 3Dconnexion "
        "SpaceMouse (optional extra), null holds the straight tip (default: path)",
    )
    p.add_argument(
        "--path",
        default="circle",
        help="paper path for --device path: circle, square, spiral, dual_loop or complex (default: circle)",
    )
    p.add_argument(
        "--speed-mm-s",
        type=float,
        default=10.0,
        help="tip speed along the path, mm/s (default 10: the paper's 0.01 mm step at 1 kHz)",
    )
    p.add_argument(
        "--loop-path", action="store_true", help="replay the path until --seconds (default: one pass)"
    )
    p.add_argument(
        "--replay",
        type=Path,
        help="CSV (header line) or JSON Lines (.jsonl) file for --device replay: fields t_s (s, "
        "never decreasing; each pose held until the next stamp), x_mm, y_mm, z_mm, qw, qx, qy, qz "
        "(a unit quaternion); # starts a comment line; example: docs/examples/replay.csv",
    )
    p.add_argument("--rate", type=float, default=1000.0, help="device loop rate, Hz (default: 1000)")
    p.add_argument("--seconds", type=float, help="stop after this many seconds (default: end of the path)")
    p.add_argument("--stiffness", type=float, default=0.2, help="spring stiffness, N/mm (default: 0.2)")
    p.add_argument("--max-force", type=float, default=3.0, help="force saturation, N (default: 3)")
    p.add_argument(
        "--stale-ms",
        type=float,
        default=50.0,
        help="an answer to a target older than this renders no force, ms (default: 50)",
    )
    p.add_argument(
        "--ramp-ms",
        type=float,
        default=250.0,
        help="after a gap the force ramps from 0 to full scale over this long, ms (default: 250)",
    )
    p.add_argument(
        "--server-timeout",
        type=float,
        default=10.0,
        help="how long to wait for the router or server to be reached and the server to appear, s "
        "(default: 10)",
    )
    p.add_argument(
        "--approach-timeout-s",
        type=float,
        default=DEFAULT_APPROACH_TIMEOUT_S,
        help="before the loop, bring the robot to the device's first pose with zero force, for "
        "at most this long, s; the server moves it within its motion limits "
        f"(default: {DEFAULT_APPROACH_TIMEOUT_S:g}; 0: start at once)",
    )
    p.add_argument("--quiet", action="store_true", help="no live line (drawn only on a terminal anyway)")
    p.add_argument("--json", type=Path, metavar="PATH", help="write the summary as JSON to PATH")
    add_zenoh_arguments(p)
    return p


def make_device(args: argparse.Namespace, client: RobotClient) -> HapticDevice:
    """The chosen back-end; path and null ask the server for the robot's length."""
    if args.device == "replay":
        return ReplayDevice(args.replay)
    length = client.info().total_length_mm
    straight = Pose((0.0, 0.0, length))
    if args.device == "path":
        return PathDevice.paper_path(args.path, length, args.rate, args.speed_mm_s, loop=args.loop_path)
    if args.device == "spacemouse":
        return SpaceMouseDevice(Pose((0.0, 0.0, 0.9 * length)))
    return NullDevice(straight)


def print_summary(s: HapticSummary) -> None:
    """The summary at exit."""
    rt = s.round_trip_us
    print(f"approach of the first pose: {s.approach_s:.3f} s")
    print(
        f"{s.ticks} ticks in {s.duration_s:.2f} s ({s.rate_hz:.1f} Hz): sent {s.sent}, answered {s.answered} "
        f"({100 * s.answered_fraction:.2f}%), superseded {s.superseded}, rejected {s.rejected}, lost "
        f"{s.lost}, deadline missed {s.deadline_missed}, expired {s.expired}; answers to other "
        f"clients ignored {s.others_answers}"
    )
    print(
        f"whole run: round trip p50 {rt['p50']:.0f} us, p99 {rt['p99']:.0f} us, p99.9 {rt['p999']:.0f} us, "
        f"max {rt['max']:.0f} us; tick lateness p99 {s.tick_lateness_us['p99']:.0f} us"
    )
    print(
        f"force max {s.force_max_n:.3f} N, mean {s.force_mean_n:.3f} N; "
        f"zero-force ticks {s.zero_force_ticks} "
        f"(stale {s.stale_ticks}, server absent {s.server_absent_ticks}), ramping {s.ramp_ticks}; "
        f"stalls of the answers {s.stalls}"
    )


def main(argv: list[str] | None = None) -> int:
    """Entry point of `pdq-haptic`; returns the process exit code (pdqik.common.cli)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    configure_logging(args.log_level, PROGRAM)
    init_zenoh_logging()
    if args.device == "replay" and args.replay is None:
        parser.error("--device replay needs --replay FILE (a CSV or JSON Lines file of poses)")
    try:
        settings = HapticSettings(
            rate_hz=args.rate,
            seconds=args.seconds,
            spring=SpringLaw(args.stiffness, args.max_force, args.stale_ms / 1e3, args.ramp_ms / 1e3),
            line_every_s=0.0 if args.quiet else 1.0,
            approach_timeout_s=args.approach_timeout_s,
        )
        options = ClientOptions(
            robot_id=args.robot_id,
            transport=options_from_args(args, role="client"),
            open_timeout_s=args.server_timeout,
        )
    except (ClientOptionsError, ProtocolError) as exc:
        parser.error(str(exc))  # exits with the usage and EXIT_USAGE
    try:
        summary = _run(args, options, settings)
    except (ClientError, ProtocolError) as exc:
        _log.error("%s", exc)
        return EXIT_FAILURE
    print_summary(summary)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(asdict(summary), indent=2))
    return EXIT_OK


def _run(args: argparse.Namespace, options: ClientOptions, settings: HapticSettings) -> HapticSummary:
    """Connects, waits for the server, runs the device loop; returns its summary."""
    with RobotClient(options) as client:
        client.wait_for_server(args.server_timeout)
        device = make_device(args, client)
        loop = HapticLoop(client, device, settings)
        signal.signal(signal.SIGINT, lambda *_: loop.stop())
        signal.signal(signal.SIGTERM, lambda *_: loop.stop())
        summary = loop.run()
        device.close()
    return summary


if __name__ == "__main__":
    sys.exit(main())
