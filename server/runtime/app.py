"""`pdq-server`: the process that serves one or more robots over Zenoh at haptic rate.

    pdq-server --robot robots/paper3.toml [--robot robots/uniform4.toml ...]
               [--rate 1000] [--deadline-us 1000] [--listen tcp/127.0.0.1:7447]
               [--rerun off|spawn|connect [URL]|serve|save FILE.rrd]

Start-up order matters for clients: open the session, refuse to start when another server
already serves one of the robots (single_server.py), declare every robot's subscriber,
publishers and queryables, warm each solver up through the whole answer
path, start the live viewer's logger process (when --rerun is not off), apply the
optional CPU affinity / SCHED_FIFO, freeze the garbage collector, and only then declare
the liveliness tokens ``<prefix>/<robot>/alive``. SIGINT and SIGTERM stop the loop
between two polls; the tokens are withdrawn, the viewer drains its last frames
(bounded by VIEWER_CLOSE_TIMEOUT_S) and the session is closed (a Zenoh session left
open hangs the interpreter at exit).

The viewer's logger is started with the spawn method, which imports this module again
in the child: keep the entry point under ``if __name__ == "__main__"``.
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from pdqik.common.cli import EXIT_FAILURE, EXIT_OK, configure_logging
from pdqik.common.config_file import parse_with_config
from pdqik.common.extras import MissingExtraError, require_extra
from pdqik.proto.errors import ProtocolError
from pdqik.proto.keys import RobotKeys
from pdqik.proto.transport import (
    TransportError,
    TransportOptions,
    endpoint_lines,
    open_from_options,
    options_from_args,
    zenoh_config,
)
from pdqik.proto.zenoh_logging import init_zenoh_logging
from pdqik.server.core.errors import ServerError
from pdqik.server.core.robot import RobotModel, load_robot
from pdqik.server.runtime.arguments import PROGRAM, build_parser, server_options
from pdqik.server.runtime.errors import RobotAlreadyServedError, ServerOptionsError, ServerStartError
from pdqik.server.runtime.gc_monitor import GcMonitor
from pdqik.server.runtime.idle_latency import IdleLatencyRequest
from pdqik.server.runtime.loop import ServerLoop
from pdqik.server.runtime.options import ServerOptions
from pdqik.server.runtime.realtime import apply_realtime
from pdqik.server.runtime.replier import Replier
from pdqik.server.runtime.ros2_face import Ros2Face, start_faces
from pdqik.server.runtime.ros2_options import Ros2FaceOptions, ros2_options_from_args
from pdqik.server.runtime.service import RobotService
from pdqik.server.runtime.single_server import ServerIdentity, check_not_served
from pdqik.server.runtime.unknown_robots import UnknownRobotWatcher
from pdqik.server.runtime.viewer_relay import attach_viewer
from pdqik.server.viewer.errors import ViewerError
from pdqik.server.viewer.options import ViewerOptions, viewer_options_from_args
from pdqik.server.viewer.viewer import Viewer

_log = logging.getLogger("pdqik.server")

#: Bound of the viewer's close at shutdown, s. The whole stop (signal to exit) is to take
#: under a second; the logger needs a batch period (50 ms) plus the file's flush for its
#: last frames, and one that cannot finish in time is killed, with the reason in the
#: stats' ``viewer.error`` (what it had not sent is lost).
VIEWER_CLOSE_TIMEOUT_S = 0.7


def _robots(paths: list[Path]) -> list[RobotModel]:
    robots = [load_robot(p) for p in paths]
    seen: dict[str, Path] = {}
    for path, robot in zip(paths, robots, strict=True):
        if robot.robot_id in seen:
            raise ServerStartError(
                f"robot id {robot.robot_id!r} is in both {str(seen[robot.robot_id])!r} and "
                f"{str(path)!r}; each robot needs its own id (its key prefix); pass each once"
            )
        seen[robot.robot_id] = path
    return robots


class _StopSignal:
    """Turns SIGINT/SIGTERM into loop.request_stop(), also before the loop exists."""

    def __init__(self) -> None:
        self.requested = False
        self.loop: ServerLoop | None = None

    def __call__(self, signum: int, _frame: object) -> None:
        self.requested = True
        if self.loop is not None:
            self.loop.request_stop()

    def install(self) -> None:
        signal.signal(signal.SIGTERM, self)
        signal.signal(signal.SIGINT, self)


@dataclass(frozen=True, slots=True)
class Settings:
    """What the command line (and --config) asks for, checked before anything starts.

    Attributes:
        options: The loop's settings.
        viewer: The live viewer's.
        transport: The Zenoh session's.
        robot_files: The robot files to serve, in order.
        ros2: The ROS 2 face over rmw_zenoh (off by default).
    """

    options: ServerOptions
    viewer: ViewerOptions
    transport: TransportOptions
    robot_files: tuple[Path, ...]
    ros2: Ros2FaceOptions = field(default_factory=Ros2FaceOptions)


def settings_of(args: argparse.Namespace) -> Settings:
    """The Settings of parsed flags.

    Raises:
        ServerOptionsError, ViewerError, TransportError: a value is not allowed (a usage error).
    """
    if not args.robot:
        raise ServerOptionsError(
            'no robot to serve: pass --robot FILE (repeatable), or robot = ["FILE", ...] in --config'
        )
    return Settings(
        server_options(args),
        viewer_options_from_args(args),
        options_from_args(args, role="server"),
        tuple(args.robot),
        ros2_options_from_args(args),
    )


def serve(settings: Settings, args: argparse.Namespace, stop: _StopSignal) -> dict:
    """Runs the server until a stop signal; returns the whole-run statistics.

    Raises:
        ServerError: a robot file is bad, or the viewer did not start.
        ProtocolError: the transport cannot be opened.
    """
    robots = _robots(list(settings.robot_files))
    with IdleLatencyRequest(args.idle_latency_us) as idle:
        _log.info("%s", idle.report.summary())
        stats = _serve(robots, settings, args, stop)
    stats["idle_latency"] = idle.report.as_dict()
    return stats


def _serve(robots: list[RobotModel], settings: Settings, args: argparse.Namespace, stop: _StopSignal) -> dict:
    """serve() once the settings are parsed: session, robots, viewer, loop."""
    options = settings.options
    gc_monitor = GcMonitor().install()
    replier = Replier()  # every robot's query replies, off the loop thread
    try:
        with open_from_options(settings.transport) as session:
            for line in endpoint_lines(zenoh_config(settings.transport)):
                _log.info("Zenoh session %s", line)
            for robot in robots:  # before anything of ours is declared: one server per robot
                check_not_served(session, RobotKeys.for_robot(robot.robot_id, options.prefix))
            start_ns = time.monotonic_ns()
            identity = ServerIdentity.of_this_process()
            services = [
                RobotService(
                    session,
                    robot,
                    options,
                    gc_monitor,
                    index=i,
                    start_ns=start_ns,
                    identity=identity,
                    replier=replier,
                )
                for i, robot in enumerate(robots)
            ]
            unknown = UnknownRobotWatcher(session, options.prefix, tuple(r.robot_id for r in robots))
            for service in services:
                service.warm_up()
            # Before apply_realtime: the logger process must not inherit the loop thread's
            # CPU pinning or SCHED_FIFO (it would compete with the loop on its own CPU).
            viewer = Viewer.start(robots, settings.viewer)
            faces = start_faces(session, services, settings.ros2)
            try:
                stats = _run(
                    services, unknown, options, gc_monitor, viewer=viewer, faces=faces, args=args, stop=stop
                )
            finally:
                viewer_stats = viewer.close(VIEWER_CLOSE_TIMEOUT_S)
                replier.close()  # before the session: what is queued goes out, within a bound
            stats["viewer"] = viewer_stats
            stats["nonblocking"] = {
                **replier.stats(),
                "queries_held_back": sum(s.queries.held_back for s in services),
                "viewer_frames_dropped": viewer_stats.get("frames_dropped", 0),
            }
            return stats
    finally:
        gc_monitor.uninstall()


def _run(
    services: list[RobotService],
    unknown: UnknownRobotWatcher,
    options: ServerOptions,
    gc_monitor: GcMonitor,
    *,
    viewer: Viewer,
    faces: list[Ros2Face],
    args: argparse.Namespace,
    stop: _StopSignal,
) -> dict:
    """Freezes the heap, declares liveliness, runs the loop until stopped; returns its stats."""
    realtime = apply_realtime(tuple(args.cpu), args.fifo_priority)
    gc_monitor.freeze()
    loop = stop.loop = ServerLoop(faces or services, options, gc_monitor, unknown_robots=unknown)
    attach_viewer(viewer, services, loop)
    for face in faces:  # after the viewer: the face calls the viewer's relay first
        face.attach()
        _log.info(
            "ROS 2 (rmw_zenoh, domain %d): %s under %s, tf every %d answer(s)",
            face.options.domain_id,
            face.robot_id,
            face.naming.namespace,
            face.options.tf_every,
        )
    for service in services:
        service.declare_alive()
        _log.info(
            "serving %s under %s/%s/* (deadline %.0f us, rate %g Hz)",
            service.robot.robot_id,
            options.prefix,
            service.robot.robot_id,
            options.deadline_ns / 1000.0,
            options.rate_hz,
        )
    _log.info("loop thread %s; gc frozen (%d objects)", realtime.summary(), gc_monitor.frozen_objects)
    if viewer.enabled:
        _log.info(
            "viewer %s (logger %s), every %d frame(s): %s",
            viewer.options.mode,
            viewer.logger_priority,
            viewer.options.every,
            ", ".join(f"{k} {v}" for k, v in viewer.endpoints.items()) or "-",
        )
    try:
        if not stop.requested:
            loop.run()
    finally:
        for service in services:
            service.withdraw()
    if loop.stop_reason is not None:
        raise RobotAlreadyServedError(loop.stop_reason)
    stats = loop.stats()
    stats["realtime"] = realtime.as_dict()
    stats["options"] = asdict(options)
    return stats


def main(argv: list[str] | None = None) -> int:
    """Entry point of `pdq-server`; returns the process exit code (pdqik.common.cli)."""
    parser = build_parser()
    args = parse_with_config(parser, sys.argv[1:] if argv is None else argv)
    # the loop thread logs: its lines must never wait on a stderr that nobody reads
    log_handler = configure_logging(args.log_level, PROGRAM, nonblocking=True)
    init_zenoh_logging()
    try:
        require_extra(PROGRAM, "server", "casadi")  # a client-only install has this entry point too
    except MissingExtraError as exc:
        _log.error("%s", exc)
        return EXIT_FAILURE
    try:
        settings = settings_of(args)
    except (ServerOptionsError, ViewerError, TransportError) as exc:
        parser.error(str(exc))  # exits with the usage and EXIT_USAGE
    stop = _StopSignal()
    stop.install()
    try:
        stats = serve(settings, args, stop)
    except (ServerError, ProtocolError) as exc:
        _log.error("%s", exc)
        return EXIT_FAILURE
    if log_handler is not None:
        stats.setdefault("nonblocking", {}).update(log_handler.stats())
    if args.stats_json is not None:
        args.stats_json.write_text(json.dumps(stats, indent=2) + "\n", encoding="utf-8")
    _log.info("stopped after %.1f s", stats["run_s"])
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
