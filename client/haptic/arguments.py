"""The command line of `pdq-haptic`: every flag, and the settings they make."""

from __future__ import annotations

import argparse
from pathlib import Path

from pdqik.client.connection import DEFAULT_APPROACH_TIMEOUT_S
from pdqik.client.haptic.clutch import ClutchSettings
from pdqik.client.haptic.devices import BACKENDS
from pdqik.client.haptic.fixtures import FixtureSettings
from pdqik.client.haptic.force import SpringLaw
from pdqik.client.haptic.freshness import FreshnessSettings
from pdqik.client.haptic.mapping import MappingSettings
from pdqik.client.haptic.passivity import PassivitySettings
from pdqik.client.haptic.rotation import IDENTITY, from_rpy_deg
from pdqik.client.haptic.settings import HapticSettings
from pdqik.common.cli import add_standard_arguments
from pdqik.proto.pose import Pose
from pdqik.proto.transport import add_zenoh_arguments

DEVICE_HELP = (
    "device back-end: path plays a paper path, replay a file, null holds the straight tip, keyboard "
    "a terminal's arrow keys (space: clutch), simulated a simulated hand on a simulated device, "
    "spacemouse a 3Dconnexion SpaceMouse, forcedimension a Force Dimension device, openhaptics a "
    "3D Systems Touch (the last three: optional extras and their SDKs) (default: path)"
)


def _stale(text: str) -> float | None:
    if text == "auto":
        return None
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--stale-ms {text!r}: give 'auto' or a number of ms") from None


def _scale(text: str) -> float | None:
    if text == "fit":
        return None
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--scale {text!r}: give 'fit' or robot mm per device mm") from None


def _on_off(text: str) -> bool:
    if text not in ("on", "off"):
        raise argparse.ArgumentTypeError(f"{text!r}: give on or off")
    return text == "on"


def add_device_arguments(p: argparse.ArgumentParser) -> None:
    """The device and its source flags."""
    p.add_argument("--device", choices=BACKENDS, default="path", help=DEVICE_HELP)
    p.add_argument(
        "--path",
        default="circle",
        help="paper path for --device path: circle, square, spiral, dual_loop or complex (default: circle)",
    )
    p.add_argument(
        "--speed-mm-s", type=float, default=10.0, help="tip speed along the path, mm/s (default 10)"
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
    p.add_argument(
        "--device-name", default="Default Device", help="OpenHaptics device name (--device openhaptics)"
    )
    p.add_argument(
        "--key-step-mm", type=float, default=1.0, help="--device keyboard: mm per key press (default 1)"
    )


def add_force_arguments(p: argparse.ArgumentParser) -> None:
    """The force law, fixtures, passivity and freshness flags."""
    p.add_argument("--stiffness", type=float, default=0.2, help="link spring stiffness, N/mm (default: 0.2)")
    p.add_argument("--max-force", type=float, default=3.0, help="force saturation, N (default: 3)")
    p.add_argument("--ramp-ms", type=float, default=250.0, help="force ramp after any gap, ms (default: 250)")
    p.add_argument(
        "--wall-stiffness", type=float, default=0.5, help="reach-boundary wall stiffness, N/mm (default: 0.5)"
    )
    p.add_argument(
        "--limited-damping",
        type=float,
        default=0.002,
        help="drag while the robot is LIMITED and at a limit, N s/mm (default: 0.002)",
    )
    p.add_argument(
        "--torque-stiffness",
        type=float,
        default=0.05,
        help="orientation spring on an active wrist, N m/rad (default: 0.05)",
    )
    p.add_argument(
        "--passivity",
        type=_on_off,
        default=True,
        metavar="on|off",
        help="time-domain passivity controller on the device port (default: on)",
    )
    p.add_argument(
        "--max-damping",
        type=float,
        default=20.0,
        help="most damping the passivity controller adds, N s/m (a device's lower limit wins; default 20)",
    )
    p.add_argument(
        "--stale-ms",
        type=_stale,
        default=None,
        metavar="auto|MS",
        help="an answer whose target is older than this renders no force, ms; auto (default) fits it to "
        "the measured round trip and jitter, within --stale-min-ms and --stale-max-ms",
    )
    p.add_argument(
        "--stale-min-ms", type=float, default=20.0, help="floor of the fitted limit, ms (default 20)"
    )
    p.add_argument(
        "--stale-max-ms", type=float, default=500.0, help="ceiling of the fitted limit, ms (default 500)"
    )


def add_mapping_arguments(p: argparse.ArgumentParser) -> None:
    """Mapping, clutch and homing flags."""
    p.add_argument(
        "--scale",
        type=_scale,
        default=1.0,
        metavar="S|fit",
        help="robot mm per device mm, or fit: the device's workspace fitted to the robot's (default 1)",
    )
    p.add_argument(
        "--fit-fraction",
        type=float,
        default=0.5,
        help="--scale fit: the device's reach maps onto this fraction of the robot's length (default 0.5)",
    )
    p.add_argument(
        "--orientation",
        choices=("mapped", "locked"),
        default="mapped",
        help="mapped: the tip turns as the handle turns; locked: it keeps its orientation (default: mapped)",
    )
    p.add_argument(
        "--frame",
        choices=("base", "camera"),
        default="base",
        help="the device's axes are the robot base's, or the camera's (--camera-rpy-deg) (default: base)",
    )
    p.add_argument(
        "--camera-rpy-deg",
        type=float,
        nargs=3,
        default=(0.0, 0.0, 0.0),
        metavar=("ROLL", "PITCH", "YAW"),
        help="--frame camera: the camera's orientation in the base frame, Rz(yaw) Ry(pitch) Rx(roll), deg",
    )
    p.add_argument(
        "--force-scale", type=float, default=1.0, help="N on the hand per N robot-side (default 1)"
    )
    p.add_argument("--clutch-button", type=int, default=0, help="index of the clutch button (default 0)")
    p.add_argument(
        "--clutch-mode",
        choices=("hold", "toggle", "none"),
        default=None,
        help="hold: detached while held; toggle: each press switches; none (default: the device's own)",
    )
    p.add_argument(
        "--homing-timeout-s", type=float, default=10.0, help="give up homing the handle after this long, s"
    )
    p.add_argument(
        "--start-mm",
        type=float,
        nargs=3,
        default=None,
        metavar=("X", "Y", "Z"),
        help="where the robot starts (the first engage anchors there), base frame, mm (default: 0 0 0.9 L)",
    )


def build_parser(description: str) -> argparse.ArgumentParser:
    """Flags of `pdq-haptic`."""
    p = argparse.ArgumentParser(
        prog="pdq-haptic", description=description, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_standard_arguments(p)
    p.add_argument("--robot-id", default="paper3", help="robot to steer (default: paper3)")
    add_device_arguments(p)
    p.add_argument("--rate", type=float, default=1000.0, help="device loop rate, Hz (default: 1000)")
    p.add_argument("--seconds", type=float, help="stop after this many seconds (default: end of the device)")
    add_force_arguments(p)
    add_mapping_arguments(p)
    p.add_argument(
        "--delay-ms",
        type=float,
        default=0.0,
        help="inject this round-trip delay inside the client (half each way), ms: to try a slow link",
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
        help="before the loop, bring the robot to its first pose with zero force, for at most this long, s "
        f"(default: {DEFAULT_APPROACH_TIMEOUT_S:g}; 0: start at once)",
    )
    p.add_argument("--quiet", action="store_true", help="no live line (drawn only on a terminal anyway)")
    p.add_argument("--json", type=Path, metavar="PATH", help="write the summary as JSON to PATH")
    add_zenoh_arguments(p)
    return p


def settings_from_args(args: argparse.Namespace, position_scale: float, start: Pose | None) -> HapticSettings:
    """The run's settings from the flags (the scale and start resolved by the caller).

    Raises:
        pdqik.client.errors.ClientOptionsError: a value out of its range (named).
    """
    frame = from_rpy_deg(*args.camera_rpy_deg) if args.frame == "camera" else IDENTITY
    return HapticSettings(
        rate_hz=args.rate,
        seconds=args.seconds,
        spring=SpringLaw(args.stiffness, args.max_force, args.ramp_ms / 1e3),
        fixtures=FixtureSettings(
            wall_stiffness_n_per_mm=args.wall_stiffness,
            limited_damping_n_s_per_mm=args.limited_damping,
            margin_damping_n_s_per_mm=args.limited_damping,
        ),
        passivity=PassivitySettings(enabled=args.passivity, max_damping_n_s_per_m=args.max_damping),
        freshness=FreshnessSettings(
            fixed_ms=args.stale_ms, min_ms=args.stale_min_ms, max_ms=args.stale_max_ms
        ),
        mapping=MappingSettings(position_scale, args.orientation, frame, args.force_scale),
        clutch=ClutchSettings(
            button=args.clutch_button, mode=args.clutch_mode, homing_timeout_s=args.homing_timeout_s
        ),
        start_pose=start,
        torque_stiffness_nm_per_rad=args.torque_stiffness,
        delay_ms=args.delay_ms,
        sim_time=args.device == "simulated",
        line_every_s=0.0 if args.quiet else 1.0,
        approach_timeout_s=args.approach_timeout_s,
    )
