"""The one home of the buffers shared by Python and the compiled code: the solver's parameter
vector, its warm-start state and its output row.

The C side never restates them: ``c_defines()`` writes them as ``#define``s into the
generated ``pdq_config.h`` of the solver (csrc/pdq_solver.h names them) and into the prelude
of the compiled wire codec (server/runtime/csrc/pdq_wire.c), and a compiled solver reports
its own layout through ``pdq_layout`` so that a stale cached library is caught at load.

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
#: The Tracker's motion state (pdq_track_step): the robot's limits, the cap on one answer's motion
#: time, this answer's time since the previous one (< 0: unknown), the motion time left unused,
#: the gap before the previous answer and the longest stream period (all s).
TRACK_STATE: tuple[str, ...] = (
    "cable_mm_s",
    "bending_rad_s",
    "max_dt_s",
    "dt_s",
    "reserve_s",
    "last_gap_s",
    "max_period_s",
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
    ("status", 1),
    ("source", 1),  # which attempt found it: 0 the direct SQP, 1 the restoration, 2 the continuation
)


def _offsets(fields: tuple[tuple[str, int], ...]) -> dict[str, int]:
    out, at = {}, 0
    for name, size in fields:
        out[name] = at
        at += size
    return out


#: Offset of every output field after the configuration.
OUTPUT_OFFSET: dict[str, int] = _offsets(OUTPUT_FIELDS)
#: Doubles after the configuration in the output row.
OUTPUT_EXTRA: int = sum(size for _, size in OUTPUT_FIELDS)
#: The warm-start state: the configuration, then the tip dual quaternion (8).
STATE_EXTRA: int = 8


def c_defines() -> str:
    """The layout as C ``#define``s (``PDQ_P_<NAME>``, ``PDQ_OUT_<NAME>`` after the configuration,
    ``PDQ_P_COUNT``, ``PDQ_OUT_EXTRA``, ``PDQ_STATE_EXTRA``)."""
    lines = ["/* Buffer layout, written by pdqik.server.core.layout: do not edit. */"]
    lines += [f"#define PDQ_P_{name.upper()} {i}" for i, name in enumerate(PARAMETERS)]
    lines.append(f"#define PDQ_P_COUNT {len(PARAMETERS)}")
    lines += [f"#define PDQ_LIMIT_{name.upper()} {i}" for i, name in enumerate(LIMITS)]
    lines += [f"#define PDQ_TRACK_{name.upper()} {i}" for i, name in enumerate(TRACK_STATE)]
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
        nx + STATE_EXTRA,
        nx + OUTPUT_EXTRA,
        0,
        nx,
        nx + OUTPUT_OFFSET["tip_position_mm"],
        nx + OUTPUT_OFFSET["residual"],
        nx + OUTPUT_OFFSET["status"],
    ]
