"""`pdq-demo`: the README's main job — a pdq-server and a simulated haptic client over Zenoh on
loopback, streaming to Rerun.

It starts pdq-server for the paper's robot on a free loopback port (recording every frame to an
.rrd file by default), runs the haptic-device loop at 1 kHz with the path back-end for one pass
of the paper's circle (0.01 mm per tick), prints the live figures and a summary, stops the server
and tells how to open the recording. Ctrl-C stops early. Flags after `--` go to pdq-server.
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

from pdqik.client.connection import ClientOptions, RobotClient
from pdqik.client.errors import ClientError, ServerAbsentError
from pdqik.client.haptic.cli import print_summary
from pdqik.client.haptic.devices import PathDevice
from pdqik.client.haptic.loop import HapticLoop, HapticSettings, HapticSummary
from pdqik.common.cli import EXIT_FAILURE, EXIT_OK, add_standard_arguments, configure_logging
from pdqik.common.processes import free_loopback_port, stop_child
from pdqik.proto.errors import ProtocolError
from pdqik.proto.transport import TransportOptions
from pdqik.proto.zenoh_logging import init_zenoh_logging

REPO = Path(__file__).resolve().parents[2]
DEFAULT_ROBOT = REPO / "robots" / "paper3.toml"
#: Where the recording and the server's statistics go: ``out/`` under the current directory (the
#: repo's out/ when run as ./docs/demo from the repo root), never into the installed package.
OUT = Path("out")
STARTUP_S = 120.0  # a cold cache compiles the solver first
PROGRAM = "pdq-demo"
_log = logging.getLogger("pdqik.client")


def build_parser() -> argparse.ArgumentParser:
    """Flags of `pdq-demo`."""
    p = argparse.ArgumentParser(
        prog=PROGRAM, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_standard_arguments(p)
    p.add_argument(
        "--robot", type=Path, default=DEFAULT_ROBOT, help="robot file (default: robots/paper3.toml)"
    )
    p.add_argument(
        "--path",
        default="circle",
        help="paper path to play: circle, square, spiral, dual_loop, complex (default: circle)",
    )
    p.add_argument(
        "--speed-mm-s", type=float, default=10.0, help="tip speed, mm/s (default 10: 0.01 mm per tick)"
    )
    p.add_argument("--seconds", type=float, help="stop after this long, s (default: one pass of the path)")
    p.add_argument(
        "--rerun",
        nargs="+",
        default=None,
        metavar="MODE",
        help="viewer: off | spawn | serve | connect [URL] | save FILE (default: save "
        "out/demo.rrd under the current directory); serve binds 127.0.0.1 and prints the browser URL",
    )
    p.add_argument(
        "--json",
        type=Path,
        metavar="PATH",
        help="write the client summary and server stats here (the server's alone always go to "
        "out/demo-server-stats.json under the current directory)",
    )
    return p


def _server_command(args: argparse.Namespace, endpoint: str, stats: Path, extra: list[str]) -> list[str]:
    rerun = args.rerun or ["save", str(OUT / "demo.rrd")]
    if rerun[0] == "save":
        Path(rerun[1]).parent.mkdir(parents=True, exist_ok=True)
    return [
        sys.executable,
        "-m",
        "pdqik.server.runtime.app",
        "--robot",
        str(args.robot),
        "--listen",
        endpoint,
        "--stats-json",
        str(stats),
        "--log-every-s",
        "5",
        "--log-level",
        args.log_level,
        "--rerun",
        *rerun,
        *extra,
    ]


def _stop(proc: subprocess.Popen) -> int:
    return stop_child(proc, timeout_s=20.0, sig=signal.SIGINT)


def main(argv: list[str] | None = None) -> int:
    """Entry point of `pdq-demo`; returns the process exit code (pdqik.common.cli)."""
    argv = sys.argv[1:] if argv is None else argv
    extra = argv[argv.index("--") + 1 :] if "--" in argv else []
    args = build_parser().parse_args(argv[: argv.index("--")] if "--" in argv else argv)
    configure_logging(args.log_level, PROGRAM)
    init_zenoh_logging()
    try:
        robot_id = _robot_id(args.robot)
    except DemoError as exc:
        _log.error("%s", exc)
        return EXIT_FAILURE
    endpoint = f"tcp/127.0.0.1:{free_loopback_port()}"
    stats_path = OUT / "demo-server-stats.json"
    stats_path.parent.mkdir(parents=True, exist_ok=True)
    cmd = _server_command(args, endpoint, stats_path, extra)
    _log.info("starting: %s", " ".join(cmd[1:]))
    server = subprocess.Popen(cmd)
    try:
        summary = _run_client(args, robot_id, endpoint, server)
    except (ClientError, ProtocolError) as exc:  # DemoError among them
        _log.error("%s", exc)
        _stop(server)
        return EXIT_FAILURE
    finally:
        code = _stop(server)
    print_summary(summary)
    stats = json.loads(stats_path.read_text()) if stats_path.exists() else {}
    _print_server(stats, args)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"client": summary.__dict__, "server": stats}, indent=2, default=str))
    return EXIT_OK if code == 0 else EXIT_FAILURE


class DemoError(ClientError):
    """The demo's robot file is unreadable, or its server did not come up."""


def _robot_id(path: Path) -> str:
    """The robot id of a robot file (the server validates the rest of it)."""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise DemoError(
            f"cannot read robot file {str(path)!r}: {exc}; pass --robot robots/paper3.toml "
            "or another robot file"
        ) from None
    robot_id = data.get("id")
    if not isinstance(robot_id, str) or not robot_id:
        raise DemoError(f"robot file {str(path)!r} has no string field 'id'; see README, Robot files")
    return robot_id


def _wait_for_server(client: RobotClient, server: subprocess.Popen) -> None:
    deadline = time.monotonic() + STARTUP_S
    while time.monotonic() < deadline:
        if server.poll() is not None:
            raise DemoError(
                f"pdq-server exited with code {server.returncode} before serving (see its output above)"
            )
        try:
            client.wait_for_server(0.5)
            return
        except ServerAbsentError:
            continue
    raise DemoError(f"pdq-server did not serve within {STARTUP_S:g} s")


def _run_client(
    args: argparse.Namespace, robot_id: str, endpoint: str, server: subprocess.Popen
) -> HapticSummary:
    # peer mode: the session opens at once and keeps connecting in the background, so a server
    # that dies during start-up is noticed here instead of in a retry loop
    opts = ClientOptions(
        robot_id, transport=TransportOptions(role="client", mode="peer", connect=(endpoint,))
    )
    with RobotClient(opts) as client:
        _wait_for_server(client, server)
        length_mm = client.info().total_length_mm  # from the server: the robot file is its to read
        device = PathDevice.paper_path(args.path, length_mm, 1000.0, args.speed_mm_s)
        loop = HapticLoop(client, device, HapticSettings(seconds=args.seconds))
        previous = signal.signal(signal.SIGINT, lambda *_: loop.stop())
        try:
            _log.info("playing the %s (%d ticks at 1 kHz) on robot %s", args.path, len(device), robot_id)
            return loop.run()
        finally:
            signal.signal(signal.SIGINT, previous)


def _print_server(stats: dict, args: argparse.Namespace) -> None:
    viewer = stats.get("viewer") or {}
    if viewer:
        print(
            f"viewer: {viewer.get('frames_recorded', 0)} frames recorded, "
            f"{viewer.get('frames_dropped', 0)} dropped"
        )
    rerun = args.rerun or ["save", str(OUT / "demo.rrd")]
    if rerun[0] == "save":
        viewer_program = Path(sys.executable).with_name("rerun")  # the one installed with rerun-sdk
        print(f"recording: {rerun[1]}  (open it with: {viewer_program} {rerun[1]})")


if __name__ == "__main__":
    sys.exit(main())
