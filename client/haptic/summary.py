"""What a haptic run records per tick (Trace) and reports at its end (HapticSummary)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pdqik.client.timing import tail_percentiles_us


@dataclass
class Trace:
    """Per tick, in order (lists of equal length).

    Attributes:
        t_s: The loop's time of the tick, s.
        tick_ns: The monotonic clock at the tick, ns.
        lateness_ns: How late the tick ran, ns.
        force_n: The magnitude of the force written to the device, N.
        env_force_n: The magnitude of the robot-side force after the guards (before the
            passivity damping), N.
        damping_n: The magnitude of the passivity controller's damping, N.
        command_step_mm: How far the target moved this tick, mm.
        penetration_mm: How far the target is beyond the boundary wall, mm.
        energy_j: The passivity observer's energy, J.
        phase: The clutch phase (clutch.Phase).
        fresh: A fresh answer rendered.
        status: The status of the answer rendered (0: none yet).
        received_status: The status of the newest answer taken this tick (0: no new one).
        answer_age_ms: The age of its target on the loop's clock, ms.
    """

    t_s: list[float] = field(default_factory=list)
    tick_ns: list[int] = field(default_factory=list)
    lateness_ns: list[int] = field(default_factory=list)
    force_n: list[float] = field(default_factory=list)
    env_force_n: list[float] = field(default_factory=list)
    damping_n: list[float] = field(default_factory=list)
    command_step_mm: list[float] = field(default_factory=list)
    penetration_mm: list[float] = field(default_factory=list)
    energy_j: list[float] = field(default_factory=list)
    phase: list[int] = field(default_factory=list)
    fresh: list[bool] = field(default_factory=list)
    status: list[int] = field(default_factory=list)
    received_status: list[int] = field(default_factory=list)
    answer_age_ms: list[float] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.force_n)


@dataclass(frozen=True)
class HapticSummary:
    """What one run measured (times us unless named, forces N, energies J, lengths mm)."""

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
    force_rms_n: float
    zero_force_ticks: int
    stale_ticks: int
    server_absent_ticks: int
    ramp_ticks: int
    approach_s: float = 0.0
    slew_limited_ticks: int = 0
    delay_ms: float = 0.0
    link_round_trip_ms: float = float("nan")
    link_jitter_ms: float = float("nan")
    stale_limit_ms: float = float("nan")
    homed: int = 0
    engages: int = 0
    detaches: int = 0
    energy_min_j: float = 0.0
    energy_final_j: float = 0.0
    dissipated_j: float = 0.0
    passivity_active_ticks: int = 0
    penetration_max_mm: float = 0.0
    wall_updates: int = 0
    tracking_error_mm: dict = field(default_factory=dict)
    last_target_mm: tuple[float, float, float] | None = None


def force_figures(trace: Trace) -> dict:
    """force_max_n, force_mean_n, force_rms_n and zero_force_ticks of a trace."""
    forces = np.array(trace.force_n) if len(trace) else np.zeros(1)
    return {
        "force_max_n": float(forces.max()),
        "force_mean_n": float(forces.mean()),
        "force_rms_n": float(np.sqrt(np.mean(forces**2))),
        "zero_force_ticks": int(np.sum(forces == 0.0)) if len(trace) else 0,
    }


def lateness_us(trace: Trace) -> dict:
    """Percentiles of the ticks' lateness, us."""
    return tail_percentiles_us(np.array(trace.lateness_ns, dtype=float) / 1e3)


def error_percentiles_mm(errors: list[float]) -> dict:
    """p50, p95 and max of tracking errors, mm (NaN when none)."""
    if not errors:
        return {"p50": float("nan"), "p95": float("nan"), "max": float("nan"), "count": 0}
    arr = np.asarray(errors)
    p50, p95 = np.percentile(arr, [50.0, 95.0])
    return {"p50": float(p50), "p95": float(p95), "max": float(arr.max()), "count": int(arr.size)}
