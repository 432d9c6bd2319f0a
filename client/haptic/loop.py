"""The haptic-device loop: read the device, publish the target, take the newest solution,
compute the force, write it to the device — on its own fixed-rate schedule (default 1 kHz).

Each tick renders the newest answer whose status renders (force.RENDERED_STATUSES) and whose
target is younger than the stale limit (its age on this client's own clock), as a spring from
the tip that target commanded to the tip the robot reached for it (so a late answer never adds
the hand's motion since); any other tick is a gap: zero force, and the force ramps back in
after it (force.ForceRamp). After a stall of the answers (a server pause shorter than the stale
limit) the force may fall at once but rises back only gradually (force.StallGuard), so that the
robot's catching up never steps it up. Every figure of the summary covers the whole run.
`pdq-haptic` is the entry point (cli.py); this module holds the loop.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from pdqik.client.connection import DEFAULT_APPROACH_TIMEOUT_S, RobotClient
from pdqik.client.errors import ClientOptionsError
from pdqik.client.haptic.devices import HapticDevice
from pdqik.client.haptic.force import RENDERED_STATUSES, ZERO_N, ForceRamp, SpringLaw, StallGuard
from pdqik.client.solution import Solution
from pdqik.client.timing import tail_percentiles_us
from pdqik.common.clock import DEFAULT_SPIN_US, PeriodicSchedule  # no casadi behind this import
from pdqik.common.progress import Progress

_NS = 1_000_000_000
#: Targets whose commanded position is kept (an answer to an older one renders no force).
COMMANDED_RING = 1024


@dataclass(frozen=True)
class HapticSettings:
    """Loop settings.

    Attributes:
        rate_hz: Loop rate, Hz.
        seconds: Stop after this long, s (None: when the device finishes, or on Ctrl-C).
        spring: The force law.
        spin_us: Busy-wait before each deadline, us.
        line_every_s: Live line period on stderr, s (0: none).
        drain_s: After the last tick, wait this long for outstanding solutions, s.
        stall_ticks: This many ticks without a new answer (the last still fresh) make a stall:
            after it the force may rise only gradually (force.StallGuard).
        approach_timeout_s: Before the first tick, stream the device's first pose with zero
            force until the robot has settled there (RobotClient.approach), for at most this
            long, s (0: start at once, wherever the robot is).
    """

    rate_hz: float = 1000.0
    seconds: float | None = None
    spring: SpringLaw = field(default_factory=SpringLaw)
    spin_us: float = DEFAULT_SPIN_US
    line_every_s: float = 1.0
    drain_s: float = 0.2
    approach_timeout_s: float = DEFAULT_APPROACH_TIMEOUT_S
    stall_ticks: int = 3

    def __post_init__(self) -> None:
        if (
            isinstance(self.stall_ticks, bool)
            or not isinstance(self.stall_ticks, int)
            or self.stall_ticks < 1
        ):
            raise ClientOptionsError(f"stall_ticks = {self.stall_ticks!r}, allowed an integer >= 1")
        if not self.approach_timeout_s >= 0.0:
            raise ClientOptionsError(
                f"approach_timeout_s = {self.approach_timeout_s!r}, allowed >= 0 s (0: no approach)"
            )


@dataclass(frozen=True)
class HapticSummary:
    """What one run measured (times us, forces N)."""

    ticks: int
    duration_s: float
    rate_hz: float
    sent: int
    answered: int
    superseded: int
    rejected: int
    lost: int
    answered_fraction: float
    deadline_missed: int
    expired: int
    not_ok: int
    others_answers: int
    round_trip_us: dict
    tick_lateness_us: dict
    force_max_n: float
    force_mean_n: float
    zero_force_ticks: int
    stale_ticks: int
    server_absent_ticks: int
    ramp_ticks: int
    approach_s: float = 0.0
    stalls: int = 0


class HapticLoop:
    """Runs a device against a robot client."""

    def __init__(self, client: RobotClient, device: HapticDevice, settings: HapticSettings) -> None:
        self.client, self.device, self.settings = client, device, settings
        self.forces: list[float] = []
        self.tick_ns: list[int] = []  # when each tick ran (time.monotonic_ns()), beside its force
        self.lateness_ns: list[int] = []
        self.stale = self.absent = self.ramping = 0
        self.approach_s = 0.0  # how long the approach of the first pose took, s
        self._stopped = False
        self._render: Solution | None = None  # the newest answer that renders
        # (sequence, commanded tip position) of the last COMMANDED_RING targets sent
        self._commanded: list[tuple[int, tuple[float, float, float]] | None] = [None] * COMMANDED_RING
        self.ramp = ForceRamp(settings.spring.ramp_in_s, 1.0 / settings.rate_hz)
        self.guard = StallGuard(settings.stall_ticks, settings.spring.ramp_in_s, 1.0 / settings.rate_hz)
        self._new_answer = False  # the rendered answer changed this tick

    def stop(self) -> None:
        """Ends the loop at the next tick (safe from a signal handler)."""
        self._stopped = True

    def run(self) -> HapticSummary:
        """Runs until the device finishes, seconds elapse, or stop(); zero force on the way out.

        Raises:
            pdqik.client.errors.ApproachTimeoutError: the robot did not settle at the device's
                first pose within approach_timeout_s (the device holds zero force).
        """
        s = self.settings
        if s.approach_timeout_s > 0.0:
            self._approach()
        sched = PeriodicSchedule(s.rate_hz)
        spin_ns = int(s.spin_us * 1e3)
        start = sched.next_deadline_ns
        next_line = start + int(s.line_every_s * _NS) if s.line_every_s > 0 else None
        total = round(s.seconds * s.rate_hz) if s.seconds is not None else None
        bar = Progress(total, "pdq-haptic", unit="tick", enabled=next_line is not None)
        try:
            while not self._stopped:
                self.lateness_ns.append(sched.wait(spin_ns, yield_gil=True))
                now = time.monotonic_ns()
                t_s = (now - start) / _NS
                if s.seconds is not None and t_s >= s.seconds:
                    break
                if not self._tick(t_s, now):
                    break
                if next_line is not None and now >= next_line:
                    next_line += int(s.line_every_s * _NS)
                    bar.advance(len(self.lateness_ns) - bar.done, self.live_line(t_s))
        finally:
            self.device.write_force(ZERO_N)
            bar.close()
        time.sleep(s.drain_s)
        return self.summary((time.monotonic_ns() - start) / _NS)

    def _approach(self) -> None:
        """Brings the robot to the device's first pose while the device holds zero force."""
        self.device.write_force(ZERO_N)
        pose = self.device.read_pose(0.0)
        if pose is None:
            return
        begin = time.monotonic()
        self.client.approach(pose, self.settings.approach_timeout_s, self.settings.rate_hz)
        self.approach_s = time.monotonic() - begin

    def _tick(self, t_s: float, now_ns: int) -> bool:
        pose = self.device.read_pose(t_s)
        if pose is None:
            return False
        sequence = self.client.send_target(pose)
        self._commanded[sequence % COMMANDED_RING] = (sequence, pose.position_mm)
        force, fresh = self._spring_force(now_ns)
        scale = self.ramp.step(fresh, now_ns)
        if scale < 1.0 and fresh:
            self.ramping += 1
            force = (scale * force[0], scale * force[1], scale * force[2])
        force = self.guard.apply(force, self._new_answer, now_ns)
        self.device.write_force(force)
        self.tick_ns.append(now_ns)
        self.forces.append((force[0] ** 2 + force[1] ** 2 + force[2] ** 2) ** 0.5)
        return True

    def _spring_force(self, now_ns: int) -> tuple[tuple[float, float, float], bool]:
        """(the spring force of the newest rendered answer, whether it is fresh).

        The spring runs from the tip commanded by the answer's own target to the tip the robot
        reached for it: the robot's shortfall for that target, never the hand's motion since.
        """
        present = self.client.server_present
        sol = self.client.latest_solution()
        self._new_answer = False
        if sol is not None and sol.status in RENDERED_STATUSES and sol is not self._render:
            self._render, self._new_answer = sol, True
        sol = self._render
        if sol is None or not present:
            self.absent += not present
            return ZERO_N, False
        spring = self.settings.spring
        age_s = (now_ns - sol.client_send_ns) / _NS  # the age of its target, on this clock
        sent = self._commanded[sol.sequence % COMMANDED_RING]
        if sent is None or sent[0] != sol.sequence or not age_s <= spring.stale_after_s:
            self.stale += 1
            return ZERO_N, False
        return spring.force_n(sent[1], sol.tip_position_mm, age_s, present), True

    def live_line(self, t_s: float) -> str:
        """One compact status line: rate, round trip p50/p99, misses, force."""
        rt = self.client.round_trips.percentiles_us()
        sol = self.client.latest_solution()
        miss = self.client.deadline_missed
        f = self.forces[-1] if self.forces else 0.0
        where = (
            "server absent"
            if not self.client.server_present
            else f"err {sol.position_error_mm:.2e} mm"
            if sol
            else "waiting"
        )
        return (
            f"t {t_s:6.1f} s  {len(self.forces) / max(t_s, 1e-9):7.1f} Hz  rt p50 {rt['p50']:6.0f} us "
            f"p99 {rt['p99']:6.0f} us  missed {miss}  force {f:5.2f} N  {where}   "
        )

    def summary(self, duration_s: float) -> HapticSummary:
        """The run's figures."""
        acc = self.client.accounting()
        pc = tail_percentiles_us(np.array(self.lateness_ns, dtype=float) / 1e3)
        forces = np.array(self.forces) if self.forces else np.zeros(1)
        ticks = len(self.forces)
        counts = self.client.inbox.counts
        return HapticSummary(
            ticks=ticks,
            duration_s=duration_s,
            rate_hz=ticks / duration_s if duration_s > 0 else 0.0,
            sent=acc["sent"],
            answered=acc["answered"],
            superseded=acc["superseded"],
            rejected=acc["rejected"],
            lost=acc["lost"],
            answered_fraction=acc["answered"] / acc["sent"] if acc["sent"] else 0.0,
            deadline_missed=self.client.deadline_missed,
            expired=counts["expired"],
            not_ok=self.client.not_ok,
            others_answers=counts["others"],
            round_trip_us=self.client.round_trips.percentiles_us(),
            tick_lateness_us=pc,
            force_max_n=float(forces.max()),
            force_mean_n=float(forces.mean()),
            zero_force_ticks=int(np.sum(forces == 0.0)),
            stale_ticks=self.stale,
            server_absent_ticks=self.absent,
            ramp_ticks=self.ramping,
            approach_s=self.approach_s,
            stalls=self.guard.stalls,
        )
