"""Whether the paper's ~10x (PDQ over the pseudo-inverse Jacobian, IJ) holds for compiled code, and
why, written from the records of results.json.

Per robot, the four primitive paths are pooled: all their steps over all their time (Eq. 13 over
the four paths at once, each path's time being its steps over its median frequency). With i the
iterations per step and c = 1 / (f i) the time per iteration (the per-call cost of the Python loop
and the ctypes call spread over the iterations),

    f_PDQ / f_IJ = (i_IJ / i_PDQ) x (c_IJ / c_PDQ)

exactly, so the paragraph can say how much of the ratio each factor makes. "About 10x" is read as
at least ``HOLDS_AT`` (half of it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from pdqik.bench.paper import reference as ref
from pdqik.bench.paper.tables import DASH, fmt, table
from pdqik.common.target_paths import PRIMITIVE_PATH_NAMES
from pdqik.server.core import algorithms as alg
from pdqik.server.core.solver import DLS_DAMPING_MM

HOLDS_AT = 5.0  # PDQ/IJ at least this: the paper's "about 10 times" holds
_CONSTRAINT = {alg.SQP_DQ: "subtraction"}  # PDQ's Table I form; the HTM algorithms have one form


@dataclass(frozen=True)
class Pooled:
    """One algorithm on one robot, its four primitive paths pooled.

    Attributes:
        algorithm: Its name (``server/core/algorithms.py``).
        sections: The robot's sections.
        steps: Path steps of the four paths.
        seconds: Their time, s (each path: steps / its median frequency).
        iterations: Iterations per step (the paths' means weighted by their steps).
        evaluations: Model evaluations per step, weighted likewise.
    """

    algorithm: str
    sections: int
    steps: int
    seconds: float
    iterations: float
    evaluations: float

    @property
    def hz(self) -> float:
        """Steps per second, Hz."""
        return self.steps / self.seconds

    @property
    def us_per_iteration(self) -> float:
        """Time per iteration, us."""
        return 1e6 * self.seconds / (self.steps * self.iterations)


def pooled(records: Sequence[dict], algorithm: str, sections: int) -> Pooled | None:
    """The pooled figures of one algorithm and robot; None unless all four primitive paths ran to
    the end with finite figures."""
    constraint = _CONSTRAINT.get(algorithm)
    rows = [
        r
        for r in records
        if r["algorithm"] == algorithm
        and r["sections"] == sections
        and r["path"] in PRIMITIVE_PATH_NAMES
        and (constraint is None or r["constraint"] == constraint)
    ]
    usable = [
        r
        for r in rows
        if r["completed"] and _finite(r, "frequency_hz", "iterations_mean", "evaluations_mean")
    ]
    if len(usable) != len(PRIMITIVE_PATH_NAMES) or len(rows) != len(usable):
        return None
    steps = sum(r["steps"] for r in usable)
    return Pooled(
        algorithm,
        sections,
        steps,
        sum(r["steps"] / r["frequency_hz"] for r in usable),
        sum(r["iterations_mean"] * r["steps"] for r in usable) / steps,
        sum(r["evaluations_mean"] * r["steps"] for r in usable) / steps,
    )


def _finite(record: dict, *keys: str) -> bool:
    return all(
        isinstance(record.get(k), (int, float)) and math.isfinite(record[k]) and record[k] > 0 for k in keys
    )


@dataclass(frozen=True)
class Comparison:
    """PDQ against one baseline on one robot (pooled)."""

    pdq: Pooled
    other: Pooled

    @property
    def ratio(self) -> float:
        """f_PDQ / f_other."""
        return self.pdq.hz / self.other.hz

    @property
    def iteration_ratio(self) -> float:
        """i_other / i_PDQ: the factor of the ratio from the iterations."""
        return self.other.iterations / self.pdq.iterations

    @property
    def cost_ratio(self) -> float:
        """c_other / c_PDQ: the factor of the ratio from the time per iteration."""
        return self.other.us_per_iteration / self.pdq.us_per_iteration


def comparisons(records: Sequence[dict], baseline: str = alg.PINV_JACOBIAN) -> list[Comparison]:
    """PDQ against ``baseline`` for every robot where both ran all four primitive paths."""
    out = []
    for n in sorted({r["sections"] for r in records}):
        pdq, other = pooled(records, alg.SQP_DQ, n), pooled(records, baseline, n)
        if pdq is not None and other is not None:
            out.append(Comparison(pdq, other))
    return out


def _span(values: Sequence[float], digits: str = ".2g") -> str:
    low, high = min(values), max(values)
    return (
        f"{low:{digits}}" if f"{low:{digits}}" == f"{high:{digits}}" else f"{low:{digits}} to {high:{digits}}"
    )


def _verdict(found: list[Comparison]) -> str:
    holding = [c.pdq.sections for c in found if c.ratio >= HOLDS_AT]
    if len(holding) == len(found):
        return "**Yes**"
    if not holding:
        return "**No**"
    return f"**Only for {len(holding)} of {len(found)} robots** ({', '.join(map(str, holding))} sections)"


SAME_WITHIN = 0.1  # iterations or costs within 10 % of each other count as the same


def _why(found: list[Comparison]) -> str:
    """Which factor moves the ratio more, and why PDQ iterates more where it does, from the figures."""
    iters = sum(abs(math.log(c.iteration_ratio)) for c in found)
    cost = sum(abs(math.log(c.cost_ratio)) for c in found)
    lines = [
        "Of the two factors the time per iteration moves the ratio more."
        if cost >= iters
        else "Of the two factors the number of iterations moves the ratio more."
    ]
    more = [c for c in found if c.pdq.iterations > (1.0 + SAME_WITHIN) * c.other.iterations]
    if more:
        lines.append(
            f"PDQ takes over {100 * SAME_WITHIN:.0f} % more iterations per step than the IJ on "
            f"{len(more)} of {len(found)} robots: its SQP goes on minimising Eq. 11 once the pose meets "
            "the tolerance (its test also asks for a short step or a small projected gradient), while "
            "the IJ stops as soon as the pose error meets it."
        )
    return " ".join(lines)


def _others(records: Sequence[dict]) -> str:
    parts = []
    for name, what in (
        (alg.DLS_JACOBIAN, f"damped least squares (`{alg.DLS_JACOBIAN}`, lambda = {DLS_DAMPING_MM:g} mm)"),
        (alg.SQP_HTM, f"the SQP driver on the HTM pose error (`{alg.SQP_HTM}`)"),
    ):
        found = comparisons(records, name)
        if found:
            parts.append(
                f"against {what} it is {_span([c.ratio for c in found])} "
                f"({_span([c.other.iterations for c in found], '.3g')} iterations per step)"
            )
    return ("The other baselines, pooled the same way: " + "; ".join(parts) + ".") if parts else ""


def paragraph(records: Sequence[dict]) -> str:
    """The report's PDQ/IJ paragraph, every figure from ``records`` (results.json)."""
    found = comparisons(records)
    if not found:
        return (
            f"PDQ and the paper's IJ (`{alg.PINV_JACOBIAN}`) did not both complete the four primitive "
            "paths on any robot."
        )
    first = found[0]
    span = f"{first.pdq.sections}" if len(found) == 1 else f"{first.pdq.sections} to {found[-1].pdq.sections}"
    return (
        f'**Does the paper\'s ~10x hold for compiled code?** {_verdict(found)}, reading "about 10x" '
        f"as at least {HOLDS_AT:g}x. Pooled over the four primitive paths, PDQ (`{alg.SQP_DQ}`) runs at "
        f"{_span([c.ratio for c in found])} times the frequency of the paper's IJ "
        f"(`{alg.PINV_JACOBIAN}`) over {span} sections ({fmt(first.ratio)}x at {first.pdq.sections} "
        f"sections; the paper: {ref.PAPER_PDQ_IJ_FREQUENCY_RATIO:.2g}x, Tables I-II). Why: the ratio is "
        "the IJ's iterations per step over PDQ's, times the IJ's time per iteration over PDQ's. The IJ "
        f"takes {_span([c.other.iterations for c in found], '.3g')} iterations per step against "
        f"PDQ's {_span([c.pdq.iterations for c in found], '.3g')} (factor "
        f"{_span([c.iteration_ratio for c in found])}), and one of its iterations costs "
        f"{_span([c.other.us_per_iteration for c in found], '.3g')} us against PDQ's "
        f"{_span([c.pdq.us_per_iteration for c in found], '.3g')} us (factor "
        f"{_span([c.cost_ratio for c in found])}); at {first.pdq.sections} sections "
        f"{fmt(first.ratio)} = {fmt(first.iteration_ratio)} x {fmt(first.cost_ratio)}. "
        f"{_why(found)} {_others(records)} The paper's 10x was measured in MATLAB (PDQ through "
        "fmincon, its IJ in the same MATLAB study, Section III); here both come from the same "
        "CasADi model code and are compiled C called the same way, so what is left is the "
        "algorithms: their iterations, and the model and step each iteration evaluates (the HTM "
        "chain of Eq. 1-3 against the dual quaternions of Eq. 4-8)."
    )


_HEADERS = (
    "Sections",
    "PDQ Hz",
    "IJ Hz",
    "PDQ/IJ",
    "PDQ iter./step",
    "IJ iter./step",
    "PDQ us/iter.",
    "IJ us/iter.",
    "from iterations",
    "from cost per iter.",
    "PDQ/DLS",
    "PDQ/SQP-HTM",
)


def claim_table(records: Sequence[dict]) -> str:
    """Per robot: PDQ and the IJ pooled, the ratio and its two factors, and PDQ over the other
    baselines."""
    others = {
        name: {c.pdq.sections: c for c in comparisons(records, name)}
        for name in (alg.DLS_JACOBIAN, alg.SQP_HTM)
    }
    rows = []
    for c in comparisons(records):
        n = c.pdq.sections
        dls, htm = others[alg.DLS_JACOBIAN].get(n), others[alg.SQP_HTM].get(n)
        rows.append(
            [
                str(n),
                fmt(c.pdq.hz, True),
                fmt(c.other.hz, True),
                fmt(c.ratio),
                fmt(c.pdq.iterations),
                fmt(c.other.iterations),
                fmt(c.pdq.us_per_iteration),
                fmt(c.other.us_per_iteration),
                fmt(c.iteration_ratio),
                fmt(c.cost_ratio),
                fmt(dls.ratio) if dls else DASH,
                fmt(htm.ratio) if htm else DASH,
            ]
        )
    return table(_HEADERS, rows)


def claim_section(records: Sequence[dict]) -> list[str]:
    """The report's section: heading, the paragraph and the table."""
    return [
        "## PDQ against the paper's IJ, both compiled",
        "",
        paragraph(records),
        "",
        "Pooled over the four primitive paths per robot (all steps over all time; the time per "
        "iteration includes the per-call cost of the Python loop). *from iterations* = IJ "
        "iterations / PDQ iterations, *from cost per iter.* = IJ us/iter. / PDQ us/iter.; their "
        "product is PDQ/IJ. Per path: *Fig. 4 data* below.",
        "",
        claim_table(records),
        "",
    ]
