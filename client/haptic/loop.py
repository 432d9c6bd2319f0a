"""The haptic-device loop, one tick at a time on its own fixed-rate schedule (default 1 kHz):

    read the device (SI)           devices/
    clutch and homing              clutch.py
    map it to a target             mapping.py
    send the target                link.py
    take the newest fresh answer   freshness.py (a staleness limit fitted to the link)
    felt limits                    fixtures.py (boundary wall, LIMITED resistance), force.py (spring)
    no step                        force.py (ramp after a gap, slew bounded by the hand's motion)
    passivity                      passivity.py (observer and controller on the device port)
    render                         devices/

A tick without a fresh answer, or while not engaged, renders no force; the force ramps back in
after it. Every figure of the summary covers the whole run. `pdq-haptic` is the entry point
(cli.py).
"""

from __future__ import annotations

import time

from pdqik.client.connection import RobotClient
from pdqik.client.errors import ClientOptionsError, ServerBusyError
from pdqik.client.haptic.clutch import Clutch, Phase
from pdqik.client.haptic.devices.model import DeviceState, HapticDevice
from pdqik.client.haptic.fixtures import BoundaryWall, Resistance, at_boundary
from pdqik.client.haptic.force import RENDERED_STATUSES, ZERO_N, ForceRamp, ForceSlew
from pdqik.client.haptic.freshness import FreshnessLimit
from pdqik.client.haptic.link import DelayLine, DirectLink
from pdqik.client.haptic.mapping import Mapping
from pdqik.client.haptic.passivity import PassivePort, PassivityController
from pdqik.client.haptic.rotation import (
    Vec3,
    add,
    clipped,
    norm,
    q_conj,
    q_mul,
    rotation_vector,
    scale,
    sub,
)
from pdqik.client.haptic.settings import HapticSettings
from pdqik.client.haptic.summary import HapticSummary, Trace, error_percentiles_mm, force_figures, lateness_us
from pdqik.client.solution import Solution
from pdqik.common.clock import PeriodicSchedule  # no casadi behind this import
from pdqik.common.progress import Progress
from pdqik.proto.pose import Pose

_NS = 1_000_000_000
__all__ = ["HapticLoop", "HapticSettings", "HapticSummary"]


class HapticLoop:
    """Runs a device against a robot client.

    Args:
        client: The robot's client (connected, its server present).
        device: The device.
        settings: The run's settings.
        link: The link to use (None: direct, or a DelayLine when settings.delay_ms > 0).
    """

    def __init__(
        self,
        client: RobotClient,
        device: HapticDevice,
        settings: HapticSettings,
        link: DirectLink | None = None,
    ) -> None:
        self.client, self.device, self.settings = client, device, settings
        info, s = device.info, settings
        if s.start_pose is None and not info.absolute:
            raise ClientOptionsError(
                f"the {info.name} device steers relative to where the robot starts: give start_pose"
            )
        period = s.period_s
        self.link = link or (DelayLine(client, s.delay_ms) if s.delay_ms > 0 else DirectLink(client))
        self.mapping = Mapping(s.mapping, info.absolute)
        self.clutch = Clutch(s.clutch, info)
        self.freshness = FreshnessLimit(s.freshness)
        self.wall, self.resistance = BoundaryWall(s.fixtures), Resistance(s.fixtures)
        stiffest = max(s.spring.stiffness_n_per_mm, s.fixtures.wall_stiffness_n_per_mm)
        self.ramp = ForceRamp(s.spring.ramp_in_s, period)
        rise = s.spring.rise_per_tick_n(period)
        self.slew = ForceSlew(stiffest, rise)

        self.homing_slew = ForceSlew(s.clutch.homing_stiffness_n_per_m / 1e3, rise)
        self.torque_slew = ForceSlew(s.torque_stiffness_nm_per_rad, info.max_torque_nm * period / 0.25)
        self.passivity = PassivityController(s.passivity, info.max_damping_n_s_per_m)
        fs = s.mapping.force_scale
        self.port = PassivePort(self.passivity, ForceSlew(stiffest * fs, rise * fs))
        device_max = info.max_force_n if info.renders_force else s.spring.max_force_n
        self.max_force_n = min(s.spring.max_force_n, device_max)
        self.trace = Trace()
        self.stale = self.absent = self.ramping = 0
        self.approach_s = 0.0  # how long the approach of the first pose took, s
        self.tracking_errors_mm: list[float] = []
        self._stopped = False
        self._held: Pose | None = s.start_pose  # the target while not engaged
        self._target: Pose | None = None
        self._command_velocity: Vec3 = ZERO_N  # mm/s
        self._state: DeviceState | None = None
        self._render: tuple[Solution, int, Pose] | None = None  # answer, produced ns, its target
        self._seen: Solution | None = None  # the newest answer taken
        self._received = 0  # its status when taken this tick (0: none new)
        self._now_ns = 0
        self._step_mm = 0.0

    def stop(self) -> None:
        """Ends the loop at the next tick (safe from a signal handler)."""
        self._stopped = True

    # -- the run ---------------------------------------------------------------------------------
    def run(self) -> HapticSummary:
        """Approach, then ticks until the device finishes, seconds elapse, or stop(); zero force
        on the way out.

        Raises:
            pdqik.client.errors.ApproachTimeoutError: the robot did not settle at the first pose
                within approach_timeout_s (the device holds zero force).
            pdqik.client.errors.ServerBusyError: the server refused this client (all slots taken).
            pdqik.client.haptic.clutch.HomingTimeoutError: the handle did not reach its centre.
        """
        s = self.settings
        self.device.write(ZERO_N)
        self._approach()
        sched = PeriodicSchedule(s.rate_hz)
        start = sched.next_deadline_ns
        next_line = start + int(s.line_every_s * _NS) if s.line_every_s > 0 else None
        total = round(s.seconds * s.rate_hz) if s.seconds is not None else None
        bar = Progress(total, "pdq-haptic", unit="tick", enabled=next_line is not None)
        try:
            while not self._stopped:
                lateness = sched.wait(int(s.spin_us * 1e3), yield_gil=True)
                wall_ns = time.monotonic_ns()
                now = start + len(self.trace) * sched.period_ns if s.sim_time else wall_ns
                t_s = (now - start) / _NS
                if s.seconds is not None and t_s >= s.seconds:
                    break
                if not self._tick(t_s, now):
                    break
                self.trace.tick_ns.append(wall_ns)
                self.trace.lateness_ns.append(lateness)
                if next_line is not None and wall_ns >= next_line:
                    next_line += int(s.line_every_s * _NS)
                    bar.advance(len(self.trace) - bar.done, self.live_line(t_s))
        finally:
            self.device.write(ZERO_N)
            bar.close()
        time.sleep(s.drain_s)
        return self.summary((time.monotonic_ns() - start) / _NS)

    def _approach(self) -> None:
        """Brings the robot to the first pose while the device holds zero force."""
        if self.device.info.absolute:
            first = self.device.read(0.0)
            if first is None:
                return
            self._held = self.mapping.target(first)
        if self.settings.approach_timeout_s <= 0.0 or self._held is None:
            return
        begin = time.monotonic()
        self.client.approach(self._held, self.settings.approach_timeout_s, self.settings.rate_hz)
        self.approach_s = time.monotonic() - begin

    # -- one tick ----------------------------------------------------------------------------------
    def _tick(self, t_s: float, now_ns: int) -> bool:
        self._now_ns = now_ns
        state = self.device.read(t_s)  # the device, SI
        if state is None:
            return False
        velocity = self._velocity(state)
        self._clutch(state, velocity, t_s)  # clutch and homing
        target, step_mm = self._next_target(state)  # the mapping
        self._step_mm = step_mm
        self.link.send(target, now_ns)  # out
        fresh = self._take_answer(now_ns)  # in: the newest fresh answer
        engaged = self.clutch.phase == Phase.ENGAGED
        force = self._felt_limits(target, fresh and engaged)  # fixtures and spring
        force = self._guarded(force, step_mm, fresh and engaged, now_ns)  # ramp, no step
        device_force = self._port(force, state, velocity)  # passivity / homing, device frame
        self.device.write(device_force, self._torque(fresh and engaged))  # render
        self._record(t_s, device_force, force, step_mm, target, fresh)
        return True

    def _velocity(self, state: DeviceState) -> Vec3:
        """The handle's velocity from the last reading, m/s (device frame)."""
        last, self._state = self._state, state
        if last is None:
            return (0.0, 0.0, 0.0)
        return scale(sub(state.position_m, last.position_m), self.settings.rate_hz)

    def _clutch(self, state: DeviceState, velocity: Vec3, t_s: float) -> None:
        clutch = self.clutch
        if clutch.phase == Phase.HOMING and not self.device.info.renders_force:
            self.device.recentre()  # a software position: homing is a re-centre
            clutch.homed_virtually(t_s)
            self._state = None
            return
        event = clutch.update(state, velocity, t_s)
        if event == "engaged":
            assert self._held is not None  # set by the approach or start_pose
            self.mapping.anchor(state, self._held)
            self.passivity.restart()
        elif event == "detached":
            self._held = self._target

    def _next_target(self, state: DeviceState) -> tuple[Pose, float]:
        """(this tick's target, how far it moved since the last one in mm)."""
        engaged = self.clutch.phase == Phase.ENGAGED
        held = self._held
        target = self.mapping.target(state) if engaged or held is None else held
        last, self._target = self._target, target
        if last is None:
            return target, 0.0
        moved = sub(target.position_mm, last.position_mm)
        self._command_velocity = scale(moved, self.settings.rate_hz)
        return target, norm(moved)

    def _take_answer(self, now_ns: int) -> bool:
        """Takes the newest answer; returns whether the one rendered is fresh."""
        answer = self.link.newest(now_ns)
        self._received = 0
        if answer is not None and answer is not self._seen:
            self._seen, self._received = answer, int(answer.status)
            produced = self.link.target_of(answer)
            if produced is not None:
                self.freshness.add((now_ns - produced[0]) / _NS)
                if answer.status in RENDERED_STATUSES:
                    self._take_rendered(answer, produced[0], produced[1])
        if self._render is None or not self.link.server_present:
            self.absent += not self.link.server_present
            self._check_busy()
            return False
        if not self.freshness.fresh((now_ns - self._render[1]) / _NS):
            self.stale += 1
            return False
        return True

    def _take_rendered(self, answer: Solution, produced_ns: int, target: Pose) -> None:
        self._render = (answer, produced_ns, target)
        self.wall.learn(answer, target.position_mm)
        if self.clutch.phase == Phase.ENGAGED and not at_boundary(answer):
            self.tracking_errors_mm.append(answer.position_error_mm)

    def _check_busy(self) -> None:
        """No answer at all while the server refuses this client BUSY: say so and stop."""
        error = self.client.last_error()
        if self._render is None and isinstance(error, ServerBusyError) and len(self.trace) > 1000:
            raise ServerBusyError(
                f"robot {self.client.options.robot_id!r} refused this client: {error}", error.status
            )

    def _felt_limits(self, target: Pose, live: bool) -> Vec3:
        """The wall at the reach boundary, the link's spring and the LIMITED resistance, N
        (base frame); zero unless engaged with a fresh answer."""
        if not live or self._render is None:
            return ZERO_N
        answer, _, commanded = self._render
        force = self.wall.force_n(target.position_mm)
        if not at_boundary(answer):  # at the boundary the wall renders the gap
            force = add(force, self.settings.spring.force_n(commanded.position_mm, answer.tip_position_mm))
        force = add(force, self.resistance.force_n(answer, self._command_velocity))
        return clipped(force, self.max_force_n)

    def _guarded(self, force: Vec3, step_mm: float, live: bool, now_ns: int) -> Vec3:
        """After a gap the force ramps in; per tick it never rises more than the hand's motion
        explains (force.ForceSlew)."""
        gain = self.ramp.step(live, now_ns)
        if live and gain < 1.0:
            self.ramping += 1
            force = scale(force, gain)
        return self.slew.apply(force, step_mm)

    def _port(self, force: Vec3, state: DeviceState, velocity: Vec3) -> Vec3:
        """The force on the hand (device frame): passivity-controlled while engaged; the homing
        force while homing; none while detached."""
        phase = self.clutch.phase
        if phase == Phase.HOMING:
            homing = self.clutch.homing_force_n(state, velocity)
            return self.homing_slew.apply(homing, norm(velocity) * 1e3 / self.settings.rate_hz)
        self.homing_slew.reset()
        on_hand = self.mapping.to_device(force)
        acts = self.device.info.renders_force and phase == Phase.ENGAGED  # a port the hand can feel
        period = self.settings.period_s
        return self.port.render(on_hand, state.position_m, period, self.max_force_n, acts, self._step_mm)

    def _torque(self, live: bool) -> Vec3:
        """The orientation spring on an active wrist, N m (device frame)."""
        info = self.device.info
        if info.max_torque_nm <= 0.0 or not live or self._render is None:
            return self.torque_slew.apply(ZERO_N, 0.0)
        answer, _, commanded = self._render
        gap = rotation_vector(q_mul(answer.tip_orientation_wxyz, q_conj(commanded.orientation_wxyz)))
        torque = clipped(scale(gap, self.settings.torque_stiffness_nm_per_rad), info.max_torque_nm)
        return self.torque_slew.apply(self.mapping.to_device(torque), 0.0)

    # -- figures ---------------------------------------------------------------------------------
    def _record(
        self, t_s: float, device_force: Vec3, force: Vec3, step_mm: float, target: Pose, fresh: bool
    ) -> None:
        tr = self.trace
        tr.t_s.append(t_s)
        tr.force_n.append(norm(device_force))
        tr.env_force_n.append(norm(force))
        tr.damping_n.append(norm(self.passivity.last_damping_n))
        tr.command_step_mm.append(step_mm)
        tr.penetration_mm.append(self.wall.penetration_mm(target.position_mm))
        tr.energy_j.append(self.passivity.energy_j)
        tr.phase.append(int(self.clutch.phase))
        tr.fresh.append(fresh)
        render = self._render
        tr.status.append(int(render[0].status) if render else 0)
        tr.received_status.append(self._received)
        tr.answer_age_ms.append((self._now_ns - render[1]) / 1e6 if render else float("nan"))

    def live_line(self, t_s: float) -> str:
        """One compact status line: rate, round trip, the staleness limit, phase, force."""
        rt = self.client.round_trips.percentiles_us()
        tr = self.trace
        f = tr.force_n[-1] if len(tr) else 0.0
        phase = Phase(tr.phase[-1]).name.lower() if len(tr) else "starting"
        where = "server absent" if not self.link.server_present else phase
        depth = tr.penetration_mm[-1] if len(tr) else 0.0
        return (
            f"t {t_s:6.1f} s  {len(tr) / max(t_s, 1e-9):7.1f} Hz  rt p50 {rt['p50'] / 1e3:6.1f} ms "
            f"p99 {rt['p99'] / 1e3:6.1f} ms  {self.freshness.describe()}  missed "
            f"{self.client.deadline_missed}  force {f:5.2f} N  wall {depth:4.1f} mm"
            f"  {where}   "
        )

    def summary(self, duration_s: float) -> HapticSummary:
        """The run's figures."""
        acc = self.client.accounting()
        counts = self.client.inbox.counts
        tr, pc, fit = self.trace, self.passivity, self.freshness
        ticks = len(tr)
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
            tick_lateness_us=lateness_us(tr),
            stale_ticks=self.stale,
            server_absent_ticks=self.absent,
            ramp_ticks=self.ramping,
            approach_s=self.approach_s,
            slew_limited_ticks=self.slew.limited_ticks,
            delay_ms=self.settings.delay_ms,
            link_round_trip_ms=fit.p50_s * 1e3,
            link_jitter_ms=fit.jitter_s * 1e3,
            stale_limit_ms=fit.limit_s * 1e3,
            homed=self.clutch.count("homed"),
            engages=self.clutch.count("engaged"),
            detaches=self.clutch.count("detached"),
            energy_min_j=pc.min_energy_j,
            energy_final_j=pc.energy_j,
            dissipated_j=pc.dissipated_j,
            passivity_active_ticks=pc.active_ticks,
            penetration_max_mm=max(tr.penetration_mm, default=0.0),
            wall_updates=self.wall.updates,
            tracking_error_mm=error_percentiles_mm(self.tracking_errors_mm),
            last_target_mm=self._target.position_mm if self._target else None,
            **force_figures(tr),
        )
