"""`pdq-haptic`: a networked haptic-device client for a pdqik server.

Connects to one robot, asks the server for its geometry, brings the robot to its start pose
(zero force), homes the device (its handle to its workspace centre), then runs the device loop
at --rate: each tick reads the device, maps its pose to a target (relative to where the robot
was at the last engage: the clutch detaches and re-engages without moving the robot), sends it,
takes the newest answer and renders what the robot feels like: a wall at the reach boundary, a
spring where the robot lags, a drag while it is LIMITED or near a limit, with a passivity
controller keeping the force stable on a delayed link. An answer renders only while its target
is younger than a staleness limit fitted to the measured round trip (--stale-ms); the force
ramps back in after any gap (--ramp-ms) and never steps up. Prints a live line, a summary at
exit, and writes --json PATH.
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
from dataclasses import asdict, replace

from pdqik.client.connection import ClientOptions, RobotClient
from pdqik.client.errors import ClientError, ClientOptionsError, ServerBusyError
from pdqik.client.haptic.arguments import build_parser, settings_from_args
from pdqik.client.haptic.devices import HapticDevice, NullDevice, PathDevice, ReplayDevice
from pdqik.client.haptic.loop import HapticLoop
from pdqik.client.haptic.mapping import fitted_scale
from pdqik.client.haptic.scenario import wall_scenario
from pdqik.client.haptic.settings import HapticSettings
from pdqik.client.haptic.summary import HapticSummary
from pdqik.common.cli import EXIT_FAILURE, EXIT_OK, configure_logging
from pdqik.proto.errors import ProtocolError
from pdqik.proto.pose import Pose
from pdqik.proto.transport import options_from_args
from pdqik.proto.zenoh_logging import init_zenoh_logging

PROGRAM = "pdq-haptic"
_log = logging.getLogger("pdqik.client")


def make_device(args: argparse.Namespace, length_mm: float) -> HapticDevice:
    """The chosen back-end (the vendor ones import their package here, and only here)."""
    name = args.device
    if name in ("replay", "path", "null"):
        return _scripted(args, length_mm)
    if name == "keyboard":
        from pdqik.client.haptic.devices.keyboard import KeyboardDevice

        return KeyboardDevice(args.key_step_mm)
    if name == "simulated":
        from pdqik.client.haptic.devices.simulated import SimulatedHandDevice

        scenario = wall_scenario(length_mm)
        return SimulatedHandDevice(scenario.script, start_m=scenario.device_start_m)
    if name == "spacemouse":
        from pdqik.client.haptic.devices.spacemouse import SpaceMouseDevice

        return SpaceMouseDevice()
    if name == "forcedimension":
        from pdqik.client.haptic.devices.forcedimension import ForceDimensionDevice

        return ForceDimensionDevice()
    from pdqik.client.haptic.devices.openhaptics import OpenHapticsDevice

    return OpenHapticsDevice(args.device_name)


def _scripted(args: argparse.Namespace, length_mm: float) -> HapticDevice:
    """The absolute sources: a replay file, a paper path, the straight tip."""
    if args.device == "replay":
        return ReplayDevice(args.replay)
    if args.device == "path":
        return PathDevice.paper_path(args.path, length_mm, args.rate, args.speed_mm_s, loop=args.loop_path)
    return NullDevice(Pose((0.0, 0.0, length_mm)))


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
        f"link: injected delay {s.delay_ms:g} ms, round trip p50 {s.link_round_trip_ms:.1f} ms, jitter "
        f"{s.link_jitter_ms:.1f} ms, staleness limit {s.stale_limit_ms:.0f} ms"
    )
    print(
        f"force max {s.force_max_n:.3f} N, mean {s.force_mean_n:.3f} N, rms {s.force_rms_n:.3f} N; "
        f"zero-force ticks {s.zero_force_ticks} (stale {s.stale_ticks}, server absent "
        f"{s.server_absent_ticks}), ramping {s.ramp_ticks}, held back (no step) {s.slew_limited_ticks}"
    )
    err = s.tracking_error_mm
    print(
        f"clutch: homed {s.homed}, engaged {s.engages}, detached {s.detaches}; wall: penetration max "
        f"{s.penetration_max_mm:.2f} mm ({s.wall_updates} updates); tracking error p50 "
        f"{err.get('p50', float('nan')):.3f} mm, p95 {err.get('p95', float('nan')):.3f} mm"
    )
    print(
        f"passivity: energy min {s.energy_min_j * 1e3:.3f} mJ, final {s.energy_final_j * 1e3:.3f} mJ, "
        f"dissipated {s.dissipated_j * 1e3:.3f} mJ over {s.passivity_active_ticks} ticks"
    )


def main(argv: list[str] | None = None) -> int:
    """Entry point of `pdq-haptic`; returns the process exit code (pdqik.common.cli)."""
    parser = build_parser(__doc__ or "")
    args = parser.parse_args(argv)
    configure_logging(args.log_level, PROGRAM)
    init_zenoh_logging()
    if args.device == "replay" and args.replay is None:
        parser.error("--device replay needs --replay FILE (a CSV or JSON Lines file of poses)")
    try:  # every range is checked before anything connects
        settings = settings_from_args(args, 1.0 if args.scale is None else args.scale, None)
        options = ClientOptions(
            robot_id=args.robot_id,
            transport=options_from_args(args, role="client"),
            open_timeout_s=args.server_timeout,
        )
    except (ClientOptionsError, ProtocolError) as exc:
        parser.error(str(exc))  # exits with the usage and EXIT_USAGE
    try:
        summary = _run(args, options, settings)
    except ServerBusyError as exc:
        _log.error("robot %r is BUSY: the server is there but refused this client: %s", args.robot_id, exc)
        return EXIT_FAILURE
    except (ClientError, ProtocolError) as exc:
        _log.error("%s", exc)
        return EXIT_FAILURE
    print_summary(summary)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(asdict(summary), indent=2))
    return EXIT_OK


def _resolved(args: argparse.Namespace, settings: HapticSettings, device: HapticDevice, length_mm: float):
    """The settings with the scale (fit) and the start pose that need the robot and device."""
    scale = args.scale
    if scale is None:
        scale = fitted_scale(device.info.workspace_radius_m, length_mm, args.fit_fraction)
    start = Pose(tuple(args.start_mm)) if args.start_mm else Pose((0.0, 0.0, 0.9 * length_mm))
    mapping = replace(settings.mapping, position_scale=scale)
    return replace(settings, mapping=mapping, start_pose=None if device.info.absolute else start)


def _run(args: argparse.Namespace, options: ClientOptions, settings: HapticSettings) -> HapticSummary:
    """Connects, waits for the server, runs the device loop; returns its summary."""
    with RobotClient(options) as client:
        client.wait_for_server(args.server_timeout)
        length_mm = client.info().total_length_mm
        device = make_device(args, length_mm)
        try:
            loop = HapticLoop(client, device, _resolved(args, settings, device, length_mm))
            signal.signal(signal.SIGINT, lambda *_: loop.stop())
            signal.signal(signal.SIGTERM, lambda *_: loop.stop())
            return loop.run()
        finally:
            device.close()


if __name__ == "__main__":
    sys.exit(main())
