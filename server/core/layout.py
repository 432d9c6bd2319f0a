"""The one home of the buffers shared by Python and the compiled code: the solver's parameter
vector, its warm-start state and its output row.

The C side never restates them: ``c_defines()`` writes them as ``#define``s into the
generated ``pdq_config.h`` of the solver (csrc/pdq_solver.h names them) and into the prelude
of the compiled wire codec (server/runtime/csrc/pdq_wire.c), and a compiled solver reports
its own layout through ``pdq_layout`` so that a stale cached library is caught at load. The
Tracker's state (``TRACK_FIELDS``) is shared the same way.

Offsets of the output row are given after the configuration: the row is the ``nx = 2n``
configuration angles (theta_1, phi_1, ...), then the fields of ``OUTPUT_FIELDS``.
"""

from __future__ import annotations

#: The parameter vector of ``pdq_solve``, in order (SolverOptions.as_params fills it).
PARAMETERS: tuple[str, ...] = (
    "tol_constraint",
    "tol_step_rad",
    "tol_optimality",
    "max_iterations",
    "weight_theta",
    "weight_phi",
    "max_step_rad",
    "quaternion_norm_tolerance",
    "mode",
    "regularisation",
    "max_backtracks",
    "continuation_steps",
    "max_evaluations",
    "restore",
    "dls_damping_mm",
)

#: The motion limiter's input vector (pdq_limit): cable speed mm/s, bending speed rad/s, time step s.
LIMITS: tuple[str, ...] = ("cable_mm_s", "bending_rad_s", "dt_s")
#: The Tracker's state (pdq_track_*), (name, number of doubles): the robot's limits (mm/s, rad/s),
#: the cap on one answer's motion time, this answer's time since the previous one (< 0: unknown),
#: the motion time left unused, the gap before the previous answer and the longest stream period
#: (all s); then the stream's flags (1.0 / 0.0): moved within the limits, the last answer was not
#: OK, a search is under way, the last search ended without a solution; the distance from that
#: search's target beyond which a new one starts (mm, or L times the rotation angle) and that
#: target (x_mm, y_mm, z_mm, w, qx, qy, qz).
TRACK_FIELDS: tuple[tuple[str, int], ...] = (
    ("cable_mm_s", 1),
    ("bending_rad_s", 1),
    ("max_dt_s", 1),
    ("dt_s", 1),
    ("reserve_s", 1),
    ("last_gap_s", 1),
    ("max_period_s", 1),
    ("limited", 1),
    ("episode", 1),
    ("searching", 1),
    ("gave_up", 1),
    ("research_distance_mm", 1),
    ("gave_up_target", 7),
)
#: What pdq_limit reports: the share of the way to the goal taken, the largest cable change (mm)
#: and the largest bending-vector change (rad) of the step taken.
LIMIT_INFO: tuple[str, ...] = ("share", "cable_change_mm", "bending_change_rad")

#: What follows the configuration in the output row: (name, number of doubles).
OUTPUT_FIELDS: tuple[tuple[str, int], ...] = (
    ("tip_dq", 8),  # achieved tip dual quaternion; its first 4 are the orientation (w, x, y, z)
    ("tip_position_mm", 3),
    ("residual", 1),  # largest constraint residual, mm
    ("position_error_mm", 1),
    ("orientation_error_rad", 1),
    ("iterations", 1),
    ("evaluations", 1),
    ("at_bound_mask", 1),  # bit i: section i ends at its bending limit
    ("status", 1),  # SolveStatus of this configuration (OK only when it meets the tolerance)
    ("source", 1),  # which attempt found it: 0 the direct SQP, 1 the restoration, 2 the continuation
    ("solve_status", 1),  # a Tracker's answer: the SolveStatus of the goal (a solve's: its own)
    ("motion", 1),  # a Tracker's answer: 0 at the goal, 1 limited on its way, 2 holding for a search
)


def _offsets(fields: tuple[tuple[str, int], ...]) -> dict[str, int]:
    """Where each field starts, counted from the first."""
    out, at = {}, 0
    for name, size in fields:
        out[name] = at
        at += size
    return out


#: Offset of every output field after the configuration.
OUTPUT_OFFSET: dict[str, int] = _offsets(OUTPUT_FIELDS)
#: Doubles after the configuration in the output row.
OUTPUT_EXTRA: int = sum(size for _, size in OUTPUT_FIELDS)
#: Where each field of the Tracker's state starts.
TRACK_OFFSET: dict[str, int] = _offsets(TRACK_FIELDS)
#: Doubles of the Tracker's state.
TRACK_SIZE: int = sum(size for _, size in TRACK_FIELDS)
#: The warm-start state: the configuration, the tip dual quaternion (8), then the warm start the
#: last pdq_solve started from (nx): what IkSolver.solve's search stays near.
STATE_EXTRA: int = 8


def state_size(nx: int) -> int:
    """Doubles of the warm-start state of a solver with ``nx`` unknowns."""
    return 2 * nx + STATE_EXTRA


def c_defines() -> str:
    """The layout as C ``#define``s (``PDQ_P_<NAME>``, ``PDQ_OUT_<NAME>`` after the configuration,
    ``PDQ_P_COUNT``, ``PDQ_LIMIT_<NAME>``, ``PDQ_TRACK_<NAME>`` and ``PDQ_TRACK_COUNT``,
    ``PDQ_OUT_EXTRA``, ``PDQ_STATE_EXTRA``)."""
    lines = ["/* Buffer layout, written by pdqik.server.core.layout: do not edit. */"]
    lines += [f"#define PDQ_P_{name.upper()} {i}" for i, name in enumerate(PARAMETERS)]
    lines.append(f"#define PDQ_P_COUNT {len(PARAMETERS)}")
    lines += [f"#define PDQ_LIMIT_{name.upper()} {i}" for i, name in enumerate(LIMITS)]
    lines += [f"#define PDQ_TRACK_{name.upper()} {TRACK_OFFSET[name]}" for name, _ in TRACK_FIELDS]
    lines.append(f"#define PDQ_TRACK_COUNT {TRACK_SIZE}")
    lines += [f"#define PDQ_OUT_{name.upper()} {OUTPUT_OFFSET[name]}" for name, _ in OUTPUT_FIELDS]
    lines.append(f"#define PDQ_OUT_EXTRA {OUTPUT_EXTRA}")
    lines.append(f"#define PDQ_STATE_EXTRA {STATE_EXTRA}")
    return "\n".join(lines) + "\n"


def expected_layout(n_sections: int) -> list[int]:
    """What ``pdq_layout`` of a compiled solver for ``n_sections`` must report."""
    nx = 2 * n_sections
    return [
        n_sections,
        nx,
        len(PARAMETERS),
        state_size(nx),
        nx + OUTPUT_EXTRA,
        0,
        nx,
        nx + OUTPUT_OFFSET["tip_position_mm"],
        nx + OUTPUT_OFFSET["residual"],
        nx + OUTPUT_OFFSET["status"],
    ]
