"""The paper's own results (Wild et al., Section III), transcribed from its text as data.

Transcribed from /work/shared/paper/pdq-continuum-ik-paper.txt, Tables I-IV and the text of
Section III-C and V. Two things the text copy leaves open are fixed here and stated in the report:

* The rows of Tables I, II and IV carry pictures of the paths instead of names. The order is taken
  to be the order in which the paper lists the paths everywhere else (Section III and Fig. 2):
  circle, square, spiral, dual loop; Table IV holds the circle and the square ("Circular and
  square paths were re-simulated").
* Fig. 4 (PDQ vs IJ for 3-6 sections) is a bar chart whose values are not given in the text. Only
  the statements quoted in ``FIG4_STATEMENTS`` are; no bar height is invented here.

Values are exactly as printed, including one likely misprint: Table IV's subtraction roll for the
circle reads 4.42e-5 rad where Table I (the same run) reads 4.42e-8 rad.
"""

from __future__ import annotations

from dataclasses import dataclass

from pdqik.server.core.algorithms import PINV_JACOBIAN, SQP_DQ

PAPER_SECTIONS = 3  # Tables I-IV are for the 3 x 55 mm robot
PAPER_PATH_ORDER = ("circle", "square", "spiral", "dual_loop")  # assumed row order, see above
MEAN = "mean"  # the tables' "Mean" row: the plain mean of the four path rows


@dataclass(frozen=True)
class PaperRow:
    """One row of a results table of the paper.

    Attributes:
        path: Path name (``PAPER_PATH_ORDER``, ``"complex"`` or ``MEAN``).
        frequency_hz: Eq. 13, path steps per second of computation, Hz.
        tip_error_mm: Mean tip position error, mm.
        pitch_rad: Mean pitch error, rad.
        yaw_rad: Mean yaw error, rad.
        roll_rad: Mean roll error, rad.
        sbs: Sequential backbone smoothness, Eq. 14, rad per section per step.
    """

    path: str
    frequency_hz: float
    tip_error_mm: float
    pitch_rad: float
    yaw_rad: float
    roll_rad: float
    sbs: float


def _rows(*rows: tuple) -> dict[str, PaperRow]:
    return {r[0]: PaperRow(*r) for r in rows}


# Table I: three-section results for the PDQ method (subtraction constraint, Eq. 12).
TABLE_I = _rows(
    ("circle", 1230.0, 1.77e-5, 4.42e-8, 8.34e-10, 4.42e-8, 7.53e-7),
    ("square", 1185.0, 9.56e-6, 5.64e-8, 8.97e-9, 5.64e-8, 2.97e-7),
    ("spiral", 1160.0, 7.30e-6, 3.49e-9, 3.40e-7, 3.49e-9, 4.07e-6),
    ("dual_loop", 1305.0, 1.00e-5, 7.80e-8, 5.04e-9, 7.17e-8, 2.85e-7),
    (MEAN, 1220.0, 1.11e-5, 4.55e-8, 8.87e-8, 4.40e-8, 1.35e-6),
)

# Table II: three-section results for the pseudo-inverse Jacobian (IJ) method.
TABLE_II = _rows(
    ("circle", 127.0, 1.62e-5, 1.68e-16, 4.89e-17, 1.58e-16, 7.53e-7),
    ("square", 125.0, 9.56e-6, 1.62e-16, 5.46e-17, 1.62e-16, 3.60e-6),
    ("spiral", 112.0, 7.75e-6, 1.53e-13, 1.13e-9, 7.68e-10, 4.37e-6),
    ("dual_loop", 127.0, 9.56e-6, 8.12e-10, 7.56e-7, 8.74e-7, 8.80e-6),
    (MEAN, 123.0, 1.08e-5, 2.03e-10, 1.89e-7, 8.75e-7, 4.37e-6),
)

# Table III: three-section PDQ results on the complex path (a single "Mean" row).
TABLE_III = _rows(("complex", 1240.0, 6.52e-5, 1.48e-5, 9.59e-7, 1.43e-5, 3.29e-7))

# Table IV: three-section PDQ, subtraction (Eq. 12) vs division (Eq. 16) constraints.
TABLE_IV = {
    "subtraction": _rows(
        ("circle", 1230.0, 1.77e-5, 4.42e-8, 8.34e-10, 4.42e-5, 7.53e-7),  # roll: sic, see above
        ("square", 1185.0, 9.56e-6, 5.64e-8, 8.97e-9, 5.64e-8, 2.97e-7),
    ),
    "division": _rows(
        ("circle", 693.0, 7.35e-6, 8.93e-7, 9.07e-7, 8.40e-7, 7.53e-7),
        ("square", 635.0, 6.49e-5, 2.10e-6, 7.45e-7, 7.75e-7, 2.97e-7),
    ),
}
# Table IV's "Frequency Difference to Subtraction" column, percent.
TABLE_IV_FREQUENCY_CHANGE_PERCENT = {"circle": -44.0, "square": -46.0}

# Fig. 4 and Section III-C / V: what the text states; the bar heights are not given numerically.
FIG4_VALUES_GIVEN = False
FIG4_STATEMENTS = (
    "A1 and A2 compare Table I and II (3 sections); B, C and D are 4, 5 and 6 sections.",
    "The IJ circular path for 5 sections (C1, C2) did not converge to a feasible value.",
    "For 6 sections the IJ method was left for 48 hours and did not converge (D1, D2: PDQ only).",
    "PDQ had the higher frequency than IJ on every path and robot.",
    "PDQ mean tip error peaked at 0.08 mm, on the square path for both 5 and 6 sections.",
    "Six sections: PDQ mean tip error 0.04 mm at a mean frequency of 850 Hz (Section V).",
    "PDQ is about 10 times faster than IJ for 3 sections (Section V; Tables I-II: 1220 / 123 Hz).",
)
# The numbers among those statements, for side-by-side rows (paper value, what it describes).
FIG4_SIX_SECTION_PDQ_MEAN_TIP_ERROR_MM = 0.04
FIG4_SIX_SECTION_PDQ_MEAN_FREQUENCY_HZ = 850.0
FIG4_PDQ_MAX_MEAN_TIP_ERROR_MM = 0.08  # square path, 5 and 6 sections
FIG4_IJ_DID_NOT_CONVERGE = ((5, "circle"), (6, "circle"), (6, "square"), (6, "spiral"), (6, "dual_loop"))
PAPER_PDQ_IJ_FREQUENCY_RATIO = TABLE_I[MEAN].frequency_hz / TABLE_II[MEAN].frequency_hz

# The hardware and software of the paper's timings (Section III), for the report.
PAPER_PLATFORM = "MATLAB R2022b fmincon/SQP on macOS Ventura, Apple M1 Pro P-core 3220 MHz, 16 GB"


def table_for(algorithm: str, constraint: str = "subtraction") -> dict[str, PaperRow]:
    """The paper's 3-section table for an algorithm: Table I (PDQ), II (IJ) or IV (division).

    Args:
        algorithm: A name of ``server/core/algorithms.py``: ``"sqp-dq"`` (PDQ) or
            ``"pinv-jacobian"`` (the paper's IJ); the paper ran no other.
        constraint: ``"subtraction"`` or ``"division"`` (PDQ only).

    Returns:
        Rows keyed by path name (``MEAN`` included where the paper has one); empty when the
        paper has no such table.
    """
    if algorithm == PINV_JACOBIAN:
        return TABLE_II
    if algorithm == SQP_DQ and constraint == "subtraction":
        return TABLE_I
    if algorithm == SQP_DQ and constraint == "division":
        return TABLE_IV["division"]
    return {}
