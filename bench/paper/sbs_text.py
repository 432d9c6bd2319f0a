"""The report's SBS section: Eq. 14 as printed against the squared form, derived from this run so
that a reader can check it (the floor of the circle, the ratios to the paper, the first step)."""

from __future__ import annotations

import math

import numpy as np

from pdqik.bench.paper import reference as ref
from pdqik.bench.paper import sbs
from pdqik.bench.paper.metrics import wrap_angle_rad
from pdqik.bench.paper.plan import COMPLEX, PDQ, PaperResults, build_path
from pdqik.bench.paper.summary import Summary
from pdqik.bench.paper.tables import find, fmt, ratio, table

SBS_PATHS = (*ref.PAPER_PATH_ORDER, COMPLEX)
FLOOR_TOLERANCE = 0.05  # the circle's SBS² may exceed its floor by this fraction
PAPER_TOLERANCE = 1.05  # ... and the paper's value (scaled to the step) by this factor


def paper_sbs(path: str) -> float:
    """The paper's PDQ SBS for a path (Table I; the complex path: Table III)."""
    return ref.TABLE_III["complex"].sbs if path == COMPLEX else ref.TABLE_I[path].sbs


def _phi(results: PaperResults, path: str) -> np.ndarray | None:
    group = results.groups.get((ref.PAPER_SECTIONS, path, *PDQ))
    if group is None or not group.first:
        return None
    return group.first["configuration_rad"][:, 1::2]


def first_step_phi_jump_rad(results: PaperResults, path: str) -> float:
    """The largest |dphi| of any section in the first path step (3 sections, PDQ), rad."""
    phi = _phi(results, path)
    if phi is None or phi.shape[0] < 2:
        return math.nan
    return float(np.max(np.abs(wrap_angle_rad(phi[1] - phi[0]))))


def circle_floor(results: PaperResults) -> tuple[float, np.ndarray] | None:
    """The circle's SBS² floor at this run's step from its measured phi turns, and the turns."""
    phi = _phi(results, "circle")
    if phi is None:
        return None
    turns = sbs.phi_turns(phi)
    return sbs.squared_floor(turns, phi.shape[0] - 1), turns


def compared(summary: Summary) -> float:
    """Our SBS² compared with the paper for this summary's path (``sbs.compared_field``)."""
    return float(getattr(summary, sbs.compared_field(summary.path)))


def form_ratios(s: Summary, step_mm: float) -> dict[str, float]:
    """Each SBS form of a summary divided by the paper's value scaled to ``step_mm``."""
    paper = paper_sbs(s.path)
    squared, linear = sbs.paper_at_step(paper, step_mm), sbs.paper_at_step(paper, step_mm, power=1)
    return {
        "eq14": s.sbs_eq14 / linear,
        "per_section": compared(s) / s.sections / squared,
        "squared": compared(s) / squared,
    }


def _forms_row(s: Summary, step_mm: float) -> list[str]:
    ratios = form_ratios(s, step_mm)
    first = "left out" if sbs.compared_field(s.path) == sbs.WITHOUT_FIRST else "kept"
    return [
        s.path,
        str(s.steps - 1),
        first,
        fmt(s.sbs_eq14),
        fmt(ratios["eq14"]),
        fmt(compared(s) / s.sections),
        fmt(ratios["per_section"]),
        fmt(compared(s)),
        fmt(ratios["squared"]),
        fmt(paper_sbs(s.path)),
    ]


def forms_table(results: PaperResults) -> str:
    """Every SBS form of the 3-section PDQ runs, each against the paper's value at this step."""
    headers = [
        "Path",
        "P (steps)",
        "First step (squared forms)",
        "Eq. 14 / rad",
        "/ paper",
        "squares / (n P) / rad²",
        "/ paper",
        "SBS² / rad²",
        "/ paper",
        "paper (Table I, III)",
    ]
    rows = []
    for path in SBS_PATHS:
        s = find(results, ref.PAPER_SECTIONS, path, PDQ)
        if s is not None:
            rows.append(_forms_row(s, results.config.step_mm))
    return table(headers, rows)


def _ranges_text(results: PaperResults) -> str:
    found = [find(results, ref.PAPER_SECTIONS, p, PDQ) for p in ref.PAPER_PATH_ORDER]
    ratios = [form_ratios(s, results.config.step_mm) for s in found if s is not None]
    if not ratios:
        return ""

    def span(key: str) -> str:
        values = [r[key] for r in ratios]
        return f"{fmt(min(values))} to {fmt(max(values))}"

    return (
        f"On the four primitive paths ours/paper is {span('eq14')} for Eq. 14 as printed, "
        f"{span('per_section')} for the squares divided by n as well, and {span('squared')} for "
        "SBS², the squares summed over the sections and averaged over the steps."
    )


def _floor_text(results: PaperResults) -> str:
    paper_steps = len(build_path("circle", 55.0 * ref.PAPER_SECTIONS, sbs.PAPER_STEP_MM)) - 1
    n, paper = ref.PAPER_SECTIONS, ref.TABLE_I["circle"].sbs
    at_paper = n * (2 * math.pi / paper_steps) ** 2
    measured = circle_floor(results)
    turns = ", ".join(f"{t:.4f}" for t in measured[1]) if measured else "not run"
    circle = find(results, n, "circle", PDQ)
    here = (
        f"At this run's step ({results.config.step_mm:g} mm, P = {circle.steps - 1}) the floor is "
        f"{fmt(measured[0])} and the circle's SBS² is {fmt(circle.sbs_squared)} (ratio "
        f"{fmt(ratio(circle.sbs_squared, measured[0]))})."
        if measured and circle
        else ""
    )
    return (
        f"**The floor.** Along the circle the tip pose turns about Z once, and so does every "
        f"section's phi (measured turns of the {n} sections in this run: {turns}), with theta "
        "constant. Whatever the solver does, P path steps that turn a phi by 2 pi give sum |dphi| "
        "= 2 pi and, by Cauchy-Schwarz, sum dphi² >= (2 pi)² / P, with equality for equal steps. "
        f"So Eq. 14 is at least 2 pi / P = {fmt(2 * math.pi / paper_steps)} at the paper's 0.01 mm "
        f"step (P = {paper_steps}), {2 * math.pi / paper_steps / paper:.0f} times the paper's "
        f"{fmt(paper)}: Eq. 14 as printed cannot be what was computed. The squared form has the "
        f"floor n (2 pi / P)² = {fmt(at_paper)} there; the paper's {fmt(paper)} is "
        f"{100 * (1 - paper / at_paper):.1f} % under it (ratio {fmt(at_paper / paper)}), which a "
        f"slightly longer path, P = {sbs.implied_steps(paper, np.ones(n)):.0f}, would explain (the "
        f"paper does not give its discretisation). {here}"
    )


def _first_step_text(results: PaperResults) -> str:
    jumps = {p: first_step_phi_jump_rad(results, p) for p in sorted(sbs.PHI_FREE_START_PATHS)}
    listed = ", ".join(f"{p} {fmt(v)} rad" for p, v in jumps.items() if math.isfinite(v))
    return (
        "**The first step.** The dual loop starts at its crossing, on the Z axis, where the tip "
        "pose fixes the robot's shape but not its turn about Z (phi is free). The solver reaches "
        "it from the first guess at one turn, and the first path step turns the shape to the "
        "one the path continues with: a phi jump of a size the path does not set and that does "
        "not shrink with the step (it alone would add n dphi² / P). Paths that start on the Z "
        "axis are therefore compared without their first step; the largest |dphi| of their first "
        f"step in this run (3 sections, PDQ): {listed or 'not run'}."
    )


def sbs_section(results: PaperResults) -> list[str]:
    """The SBS choice: definitions, the derivation from this run, and the forms side by side."""
    step = results.config.step_mm
    return [
        "### Choice: SBS (Eq. 14 as printed, and the squared form the paper's values follow)",
        "A path of P + 1 points has P path steps. With dphi wrapped into (-pi, pi] (Eq. 10's mod "
        "2 pi): `sbs_eq14` = 1/(nP) sum_k sum_i (|dtheta_i(k)| + |dphi_i(k)|), Eq. 14 as printed, "
        "rad; `sbs_squared` = 1/P sum_k sum_i (dtheta_i(k)² + dphi_i(k)²), rad², the form "
        "compared with Tables I-IV; `sbs_squared_without_first_step`, the same over k = 2..P. "
        "The approach from the first guess (0.01 rad) to the first path point is not a path step "
        "and is in none of them.",
        "",
        _floor_text(results),
        "",
        _first_step_text(results),
        "",
        "**The other paths.** The table has every form for the 3-section PDQ runs, each divided "
        "by the paper's value scaled to this run's step (each angle step is proportional to the "
        f"path step: x (step / 0.01 mm)² for the squared forms, x step / 0.01 mm for Eq. 14; "
        f"here {step:g} mm). " + _ranges_text(results),
        "",
        forms_table(results),
        "",
    ]


def target_rows(results: PaperResults) -> list[list[str]]:
    """The SBS targets: the circle at its floor, and no path above the paper (3 sections, PDQ)."""
    rows = []
    floor = circle_floor(results)
    circle = find(results, ref.PAPER_SECTIONS, "circle", PDQ)
    if floor and circle:
        over = circle.sbs_squared / floor[0]
        rows.append(
            [
                f"PDQ circle SBS² within {100 * FLOOR_TOLERANCE:.0f} % of its floor n (2 pi / P)² "
                "(3 sections)",
                f"{fmt(circle.sbs_squared)} vs floor {fmt(floor[0])} (ratio {fmt(over)})",
                "yes" if abs(over - 1.0) <= FLOOR_TOLERANCE else "no",
            ]
        )
    found = [find(results, ref.PAPER_SECTIONS, p, PDQ) for p in ref.PAPER_PATH_ORDER]
    ratios = [
        (compared(s) / sbs.paper_at_step(paper_sbs(s.path), results.config.step_mm), s.path)
        for s in found
        if s is not None
    ]
    if ratios:
        worst, path = max(ratios)
        rows.append(
            [
                f"PDQ SBS² at most {PAPER_TOLERANCE:g} x Table I at this step, primitive paths "
                "(first step excluded on paths starting on the Z axis), 3 sections",
                f"ours/paper up to {fmt(worst)} ({path}); see *Choices: SBS*",
                "yes" if worst <= PAPER_TOLERANCE else "no",
            ]
        )
    return rows
