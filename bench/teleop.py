"""`pdq-bench teleop`: teleoperation through a delayed link, with and without passivity control.

    pdq-bench teleop --delay-ms 0 20 50 100 [--passivity on|off|both] [--json PATH]

A pdq-server serves the paper's robot on a free loopback port. For each round-trip delay (held
inside the client process, half each way: client/haptic/link.DelayLine) and each passivity
setting, a simulated hand on a simulated device (client/haptic/devices/simulated.py) runs the
scenario of client/haptic/scenario.py over the real server: homing, engage, free motion, out to
the reach boundary and 16 mm beyond it, held against the wall, clutch, back while detached,
re-engage, back inside. The loop runs on simulated time (each tick one period; the delays are
exact in ticks: each tick first waits for the server's answer to the last target sent, so a
slow or loaded machine changes how long a run takes, not its figures), paced in real time.

Figures per run: the passivity observer's energy (min and final, J: below 0 means the
teleoperator gave the hand energy it never put in), the force on the hand (max and rms, N),
the wall's penetration (max and while held, mm) and where the hand ended up against it, the
clutch events, the tracking error (robot tip vs command, mm), steps (ticks whose robot-side force
rose more than the hand's motion explains), the target's move at each re-engage (mm), whether the
hand settled (speed over the last 0.2 s, mm/s). Exits 1 when a run with passivity on observed
negative energy, stepped its force, jumped its target or did not settle.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pdqik.bench.errors import BenchOptionsError
from pdqik.bench.served import ServedRobot
from pdqik.client.connection import ClientOptions, RobotClient
from pdqik.client.haptic.clutch import Phase
from pdqik.client.haptic.devices.simulated import SimulatedHandDevice
from pdqik.client.haptic.link import DelayLine
from pdqik.client.haptic.loop import HapticLoop
from pdqik.client.haptic.passivity import PassivitySettings
from pdqik.client.haptic.scenario import Scenario, wall_scenario
from pdqik.client.haptic.settings import HapticSettings
from pdqik.client.haptic.summary import HapticSummary
from pdqik.proto.transport import TransportOptions

DEFAULT_ROBOT = Path(__file__).resolve().parents[1] / "robots" / "paper3.toml"
#: Energy below this counts as generated, J (rounding of sums of ~1e-7 J terms).
ENERGY_TOLERANCE_J = 1e-9
#: The hand has settled when its speed stayed below this over the last SETTLE_S, mm/s.
SETTLED_MM_S = 2.0
SETTLE_S = 0.2
#: A re-engage may move the target by at most this, mm (a tick of the hand's own motion).
ENGAGE_JUMP_MM = 0.5


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of `pdq-bench teleop`."""
    p.add_argument(
        "--delay-ms",
        type=float,
        nargs="+",
        default=[50.0],
        help="injected round-trip delays, ms (several: one run each; default 50)",
    )
    p.add_argument(
        "--passivity",
        choices=("on", "off", "both"),
        default="both",
        help="passivity controller on, off, or both in the same run (default: both)",
    )
    p.add_argument("--robot", type=Path, default=DEFAULT_ROBOT, help="robot file (default paper3)")
    p.add_argument("--json", type=Path, default=None, metavar="PATH", help="write the figures here")


@dataclass
class TeleopRun:
    """One run's parts, for figures and tests."""

    loop: HapticLoop
    device: SimulatedHandDevice
    scenario: Scenario
    summary: HapticSummary


def run_loop(
    endpoint: str,
    robot_id: str,
    length_mm: float,
    delay_ms: float,
    passivity: bool,
    stall_s: tuple[float, float] | None = None,
) -> TeleopRun:
    """One run of the scenario over the server at ``endpoint``, through a delay line of
    ``delay_ms`` (and a stall of the answers: (begin, length) s, if given)."""
    scenario = wall_scenario(length_mm)
    transport = TransportOptions(role="client", mode="client", connect=(endpoint,))
    with RobotClient(ClientOptions(robot_id, transport=transport)) as client:
        client.wait_for_server(60.0)
        device = SimulatedHandDevice(scenario.script, start_m=scenario.device_start_m)
        settings = HapticSettings(
            passivity=PassivitySettings(enabled=passivity),
            start_pose=scenario.start_pose,
            delay_ms=delay_ms,
            sim_time=True,
            line_every_s=0.0,
            approach_timeout_s=10.0,
        )
        link = DelayLine(client, delay_ms, lockstep=True)  # ticks independent of the machine's speed
        if stall_s is not None:
            link.stall(*stall_s)
        loop = HapticLoop(client, device, settings, link=link)
        summary = loop.run()
    return TeleopRun(loop, device, scenario, summary)


def run_scenario(endpoint: str, robot_id: str, length_mm: float, delay_ms: float, passivity: bool) -> dict:
    """One run of the scenario over the server at ``endpoint``; returns its figures."""
    return {
        "delay_ms": delay_ms,
        "passivity": passivity,
        **figures(run_loop(endpoint, robot_id, length_mm, delay_ms, passivity)),
    }


def figures(run: TeleopRun) -> dict:
    """What one run showed (see the module's docstring)."""
    loop, device, scenario, summary = run.loop, run.device, run.scenario, run.summary
    tr = loop.trace
    t = np.array(tr.t_s)
    engaged = np.array(tr.phase) == int(Phase.ENGAGED)
    force = np.array(tr.force_n)
    pen = np.array(tr.penetration_mm)
    push = (t >= scenario.push_s[0]) & (t < scenario.push_s[1])
    return {
        "energy_min_j": float(min(tr.energy_j, default=0.0)),
        "energy_final_j": float(tr.energy_j[-1]) if len(tr) else 0.0,
        "dissipated_j": summary.dissipated_j,
        "passivity_active_ticks": summary.passivity_active_ticks,
        "force_max_n": float(force[engaged].max()) if engaged.any() else 0.0,
        "force_rms_n": float(np.sqrt(np.mean(force[engaged] ** 2))) if engaged.any() else 0.0,
        "penetration_max_mm": float(pen.max()) if len(pen) else 0.0,
        "penetration_held_mm": _stats(pen[push]),
        "clutch": {"homed": summary.homed, "engaged": summary.engages, "detached": summary.detaches},
        "tracking_error_mm": summary.tracking_error_mm,
        "steps": _steps(loop),
        "engage_target_jump_mm": _engage_jumps(tr),
        "settle_speed_mm_s": _settle_speed(device),
        "link_round_trip_ms": summary.link_round_trip_ms,
        "stale_limit_ms": summary.stale_limit_ms,
        "stale_ticks": summary.stale_ticks,
        "answered": summary.answered,
        "sent": summary.sent,
    }


def _stats(values: np.ndarray) -> dict:
    if values.size == 0:
        return {"mean": math.nan, "max": math.nan}
    return {"mean": float(values.mean()), "max": float(values.max())}


def _steps(loop: HapticLoop) -> dict:
    """Ticks whose robot-side force rose more than stiffness x command step + the ramp's rate."""
    tr = loop.trace
    k, ramp = loop.slew.stiffness_n_per_mm, loop.slew.rise_per_tick_n
    f, steps = tr.env_force_n, tr.command_step_mm
    excess = [f[i] - f[i - 1] - (k * steps[i] + ramp) for i in range(1, len(f))]
    return {"ticks": sum(1 for e in excess if e > 1e-9), "largest_excess_n": max(excess, default=0.0)}


def _engage_jumps(tr) -> list[float]:
    """How far the target moved at each tick that engaged, mm."""
    return [
        tr.command_step_mm[i]
        for i in range(1, len(tr))
        if tr.phase[i] == int(Phase.ENGAGED) and tr.phase[i - 1] != int(Phase.ENGAGED)
    ]


def _settle_speed(device: SimulatedHandDevice) -> float:
    """The hand's largest speed over the last SETTLE_S of the run, mm/s."""
    t = np.array(device.trace_t_s)
    x = np.array(device.trace_position_m)
    if len(t) < 3:
        return math.nan
    v = np.linalg.norm(np.diff(x, axis=0), axis=1) / np.maximum(np.diff(t), 1e-9) * 1e3
    tail = t[1:] >= t[-1] - SETTLE_S
    return float(v[tail].max())


def problems(fig: dict) -> list[str]:
    """What a run with passivity on must not show."""
    out = []
    if fig["energy_min_j"] < -ENERGY_TOLERANCE_J:
        out.append(f"observed energy went to {fig['energy_min_j'] * 1e3:.4f} mJ (< 0)")
    if fig["steps"]["ticks"]:
        out.append(f"the force stepped up at {fig['steps']['ticks']} ticks")
    if any(j > ENGAGE_JUMP_MM for j in fig["engage_target_jump_mm"]):
        out.append(f"a re-engage moved the target by {max(fig['engage_target_jump_mm']):.3f} mm")
    if not fig["settle_speed_mm_s"] <= SETTLED_MM_S:
        out.append(f"the hand did not settle (speed {fig['settle_speed_mm_s']:.2f} mm/s at the end)")
    return out


def _print(fig: dict) -> None:
    held = fig["penetration_held_mm"]
    err = fig["tracking_error_mm"]
    print(
        f"  delay {fig['delay_ms']:5.0f} ms, passivity {'on ' if fig['passivity'] else 'off'}: energy min "
        f"{fig['energy_min_j'] * 1e3:+8.4f} mJ, final {fig['energy_final_j'] * 1e3:+8.3f} mJ, dissipated "
        f"{fig['dissipated_j'] * 1e3:7.3f} mJ ({fig['passivity_active_ticks']} ticks); force max "
        f"{fig['force_max_n']:.2f} N, rms {fig['force_rms_n']:.2f} N"
    )
    print(
        f"      wall penetration max {fig['penetration_max_mm']:.2f} mm, held {held['mean']:.2f} mm; clutch "
        f"{fig['clutch']}; tracking error p50 {err['p50']:.3f} mm p95 {err['p95']:.3f} mm; steps "
        f"{fig['steps']['ticks']}; re-engage target move max "
        f"{max(fig['engage_target_jump_mm'], default=0.0):.3f} mm; hand speed at the end "
        f"{fig['settle_speed_mm_s']:.2f} mm/s; link rt {fig['link_round_trip_ms']:.1f} ms, stale limit "
        f"{fig['stale_limit_ms']:.0f} ms"
    )


def run(args: argparse.Namespace) -> int:
    """Entry point of the sub-command."""
    from pdqik.server.core.robot import load_robot  # the robot file only: no solver is built here

    if any(not 0.0 <= d <= 2000.0 for d in args.delay_ms):
        raise BenchOptionsError(f"--delay-ms {args.delay_ms}: each delay must be 0 to 2000 ms")
    robot = load_robot(args.robot)
    modes = {"on": [True], "off": [False], "both": [True, False]}[args.passivity]
    runs = []
    print(f"pdq-bench teleop: {robot.robot_id}, the wall scenario (client/haptic/scenario.py)")
    with ServedRobot(args.robot, robot.robot_id) as served:
        for delay in args.delay_ms:
            for on in modes:
                fig = run_scenario(served.endpoint, robot.robot_id, robot.total_length_mm, delay, on)
                fig["problems"] = problems(fig) if on else []
                _print(fig)
                runs.append(fig)
    failed = [f for f in runs if f["problems"]]
    for f in failed:
        print(f"  FAILED at {f['delay_ms']:g} ms with passivity on: {'; '.join(f['problems'])}")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"runs": runs}, indent=2, default=float) + "\n", encoding="utf-8")
    return 1 if failed else 0
