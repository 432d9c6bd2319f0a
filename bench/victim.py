"""The 1 kHz client an attack is measured against: pdq-haptic's loop on the paper's circle, in a
process of its own (spawned), so that the attacker's Python shares no GIL with it.

It streams until its ``stop`` event is set (bounded by ``max_seconds``), recording the time of
every tick, its force and how far its command moved, and the arrival time and status of every
solution of its own; the parent gets them back through a queue, with the loop's whole-run
summary and the bound its force's rise per tick must keep (force.ForceSlew).
"""

from __future__ import annotations

import threading
import time
from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class VictimJob:
    """One victim client.

    Attributes:
        endpoint: The server's endpoint, e.g. "tcp/127.0.0.1:7447".
        robot_id: The robot to steer.
        total_length_mm: The robot's length (the circle is sized by it).
        max_seconds: Longest run, s (the parent normally stops it earlier).
        client_id: Its client id (None: a random one, as pdq-haptic's default).
        lift_mm: The circle is lifted along Z by this much (> 0 takes it beyond the robot's
            reach, so that the spring pulls: a force to watch), mm.
    """

    endpoint: str
    robot_id: str
    total_length_mm: float
    max_seconds: float = 60.0
    client_id: str | None = None
    lift_mm: float = 0.0


def run_victim(job: VictimJob, ready, stop, results) -> None:
    """Runs the victim (the target of a spawned Process): sets ``ready`` once streaming, stops
    when ``stop`` is set, puts its figures on ``results``."""
    from pdqik.client.connection import ClientOptions, RobotClient
    from pdqik.client.haptic.devices import PathDevice
    from pdqik.client.haptic.loop import HapticLoop
    from pdqik.client.haptic.settings import HapticSettings
    from pdqik.common.target_paths import make_path
    from pdqik.proto.transport import TransportOptions

    arrivals: list[tuple[int, int]] = []
    transport = TransportOptions(role="client", mode="client", connect=(job.endpoint,))
    opts = ClientOptions(robot_id=job.robot_id, transport=transport, client_id=job.client_id)

    def on_solution(solution) -> None:
        arrivals.append((time.monotonic_ns(), int(solution.status)))

    with RobotClient(opts, on_solution=on_solution) as client:
        client.wait_for_server(60.0)
        poses = make_path("circle", job.total_length_mm, step_mm=0.01).poses()  # 10 mm/s at 1 kHz
        poses[:, 2] += job.lift_mm
        device = PathDevice(poses, 1000.0, loop=True)
        loop = HapticLoop(client, device, HapticSettings(seconds=job.max_seconds, line_every_s=0.0))

        def watch() -> None:
            while not stop.wait(0.05):
                if loop.trace.tick_ns:
                    ready.set()
            loop.stop()

        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
        summary = loop.run()
        watcher.join(timeout=5.0)
        results.put(
            {
                "client_id": client.client_id,
                "summary": asdict(summary),
                "tick_ns": loop.trace.tick_ns,
                "forces_n": loop.trace.force_n,
                "command_step_mm": loop.trace.command_step_mm,
                "step_bound": {
                    "stiffness_n_per_mm": loop.slew.stiffness_n_per_mm,
                    "rise_per_tick_n": loop.slew.rise_per_tick_n,
                },
                "arrivals": arrivals,
            }
        )
