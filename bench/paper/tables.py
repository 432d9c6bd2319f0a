"""Markdown tables of the paper's evaluation: ours beside the paper's values, with the ratio.

Every comparison row comes in three: ``ours``, ``paper`` and ``ours/paper``. Cells hold plain
numbers (``%.3g``, frequencies as integers) so that they can be read back; a cell the paper has
no value for holds ``DASH``. A number that is not finite is printed as ``nan`` and never hidden.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

from pdqik.bench.paper import reference as ref
from pdqik.bench.paper import sbs
from pdqik.bench.paper.plan import (
    BASELINES,
    COMPLEX,
    COMPLEX_AIM_AT_L,
    DIV,
    IJ,
    PDQ,
    PLAN_PATHS,
    VARIANTS,
    PaperResults,
)
from pdqik.bench.paper.spikes import spike_stats
from pdqik.bench.paper.summary import Summary

DASH = "–"  # the paper gives no value here
OURS, PAPER, RATIO = "ours", "paper", "ours/paper"
_PAPER_METRICS = ("frequency_hz", "tip_error_mm", "pitch_rad", "yaw_rad", "roll_rad")
METRICS = (*_PAPER_METRICS, sbs.SQUARED, sbs.WITHOUT_FIRST, "sbs_eq14")
METRIC_HEADERS = (
    "Frequency / Hz",
    "Tip error / mm",
    "Pitch / rad",
    "Yaw / rad",
    "Roll / rad",
    "SBS² / rad²",
    "SBS² without step 1 / rad²",
    "SBS Eq. 14 / rad",
)
_SUMMARY_FIELD = {"tip_error_mm": "tip_error_mm_mean"}  # our name for the paper's mean tip error
SBS_NOTE = (
    "SBS columns (see *Choices: SBS*): SBS² is the sum over sections of squared steps of theta "
    "and phi, averaged over the path steps, the form the paper's values follow; *without step 1* "
    "leaves out the first path step, and is the one compared for paths that start on the Z axis "
    "(spiral, dual loop, complex), where the robot may turn freely about Z; Eq. 14 is the "
    "formula as printed. The paper's row holds its one SBS value under all three, scaled to "
    "this run's step ({step} mm: x {squared:g} for SBS², x {linear:g} for Eq. 14; 1 at the "
    "paper's 0.01 mm)."
)


def fmt(value: float | None, integer: bool = False) -> str:
    """A number as a table cell: ``DASH`` for None, ``%.0f`` or ``%.3g`` otherwise."""
    if value is None:
        return DASH
    if not math.isfinite(value):
        return "nan"
    return f"{value:.0f}" if integer and abs(value) >= 1.0 else f"{value:.3g}"


def ratio(ours: float | None, paper: float | None) -> float | None:
    """ours / paper, or None when either is missing or the paper's value is 0."""
    if ours is None or paper is None or paper == 0.0:
        return None
    return ours / paper


def table(headers: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    """A GitHub-flavoured Markdown table."""
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def find(results: PaperResults, sections: int, path: str, variant: tuple[str, str]) -> Summary | None:
    """The summary of one (sections, path, algorithm, constraint), or None when not run."""
    for s in results.summaries:
        if (s.sections, s.path, s.algorithm, s.constraint) == (sections, path, *variant):
            return s
    return None


def values_of(summary: Summary) -> dict[str, float]:
    """The paper's six metrics from one of our summaries."""
    return {m: float(getattr(summary, _SUMMARY_FIELD.get(m, m))) for m in METRICS}


def mean_values(summaries: Sequence[Summary]) -> dict[str, float]:
    """The tables' "Mean" row: the plain mean over paths of each metric, as the paper does."""
    return {m: sum(values_of(s)[m] for s in summaries) / len(summaries) for m in METRICS}


def paper_values(paper: ref.PaperRow | None, step_mm: float) -> dict[str, float]:
    """A row of the paper under our metric names, its SBS scaled to ``step_mm`` (``sbs.py``)."""
    if paper is None:
        return {}
    values = {m: float(getattr(paper, m)) for m in _PAPER_METRICS}
    values[sbs.SQUARED] = values[sbs.WITHOUT_FIRST] = sbs.paper_at_step(paper.sbs, step_mm)
    values["sbs_eq14"] = sbs.paper_at_step(paper.sbs, step_mm, power=1)
    return values


def sbs_note(step_mm: float) -> str:
    """The sentence under every table with SBS columns."""
    squared, linear = sbs.paper_at_step(1.0, step_mm), sbs.paper_at_step(1.0, step_mm, power=1)
    return SBS_NOTE.format(step=f"{step_mm:g}", squared=squared, linear=linear)


def triple(label: Sequence[str], ours: dict[str, float], paper_values: dict[str, float]) -> list[list[str]]:
    """The ours / paper / ratio rows of one comparison, after the leading ``label`` cells."""
    rows = [[*label, OURS] + [fmt(ours[m], m == "frequency_hz") for m in METRICS]]
    rows.append([*label, PAPER] + [fmt(paper_values.get(m), m == "frequency_hz") for m in METRICS])
    rows.append([*label, RATIO] + [fmt(ratio(ours[m], paper_values.get(m))) for m in METRICS])
    return rows


def paper_table(
    results: PaperResults,
    variant: tuple[str, str],
    paper: dict[str, ref.PaperRow],
    sections: int = ref.PAPER_SECTIONS,
    others: tuple[tuple[str, str], ...] = (),
) -> str:
    """Table I (PDQ) or II (IJ): the four primitive paths and their mean, beside the paper; the
    ``others`` (variants the paper did not run) follow each path as rows of ours alone."""
    found: dict[tuple[str, str], list[Summary]] = {v: [] for v in (variant, *others)}
    rows, step = [], results.config.step_mm
    for path in ref.PAPER_PATH_ORDER:
        summary = find(results, sections, path, variant)
        if summary is not None:
            found[variant].append(summary)
            rows += triple([path, variant[0]], values_of(summary), paper_values(paper.get(path), step))
        for other in others:
            extra = find(results, sections, path, other)
            if extra is not None:
                found[other].append(extra)
                rows.append(_ours_row([path, other[0]], values_of(extra)))
    if found[variant]:
        rows += triple(
            [ref.MEAN, variant[0]], mean_values(found[variant]), paper_values(paper.get(ref.MEAN), step)
        )
    rows += [_ours_row([ref.MEAN, v[0]], mean_values(found[v])) for v in others if found[v]]
    return table(["Path", "Algorithm", "Source", *METRIC_HEADERS], rows)


def _ours_row(label: Sequence[str], ours: dict[str, float]) -> list[str]:
    return [*label, OURS] + [fmt(ours[m], m == "frequency_hz") for m in METRICS]


def aim_text(summary: Summary) -> str:
    """Which complex path a row is: where its tip z axis points, and how far it stays feasible."""
    if summary.path == COMPLEX:
        return "away from (0, 0, 0): this report's default, reachable throughout"
    first = summary.first_infeasible_step
    where = (
        f"infeasible from step {first} of {summary.steps} ({100.0 * first / summary.steps:.1f} % of the path)"
        if first >= 0
        else "feasible throughout"
    )
    return f"at (0, 0, L): the paper's wording, {where}"


def complex_table(results: PaperResults, sections: int = ref.PAPER_SECTIONS) -> str:
    """Table III: PDQ on the complex path (both aims), beside the paper's single row."""
    rows = []
    paper = paper_values(ref.TABLE_III["complex"], results.config.step_mm)
    for path in (COMPLEX, COMPLEX_AIM_AT_L):
        summary = find(results, sections, path, PDQ)
        if summary is not None:
            found = triple([path, aim_text(summary)], values_of(summary), paper)
            for row in found[1:]:  # the paper and ratio rows: the aim in short
                row[1] = aim_text(summary).split(":")[0]
            rows += found
    return table(["Path", "Tip z axis points", "Source", *METRIC_HEADERS], rows)


def _change_percent(sub: Summary, div: Summary) -> float:
    return 100.0 * (div.frequency_hz - sub.frequency_hz) / sub.frequency_hz


def division_table(results: PaperResults, sections: int = ref.PAPER_SECTIONS) -> str:
    """Table IV: subtraction (Eq. 12) vs division (Eq. 16), same run, beside the paper."""
    headers = ["Path", "Constraint", "Source", "Frequency / Hz", "Frequency change / %", *METRIC_HEADERS[1:]]
    rows = []
    for path in ("circle", "square"):
        sub, div = find(results, sections, path, PDQ), find(results, sections, path, DIV)
        if sub is None or div is None:
            continue
        paper_on = sections == ref.PAPER_SECTIONS
        for name, summary, change in (
            ("subtraction", sub, None),
            ("division", div, _change_percent(sub, div)),
        ):
            paper = ref.TABLE_IV[name].get(path) if paper_on else None
            paper_change = (
                ref.TABLE_IV_FREQUENCY_CHANGE_PERCENT.get(path) if paper_on and change is not None else None
            )
            for source_row in triple(
                [path, name], values_of(summary), paper_values(paper, results.config.step_mm)
            ):
                source = source_row[2]
                cell = {OURS: fmt(change), PAPER: fmt(paper_change), RATIO: DASH}[source]
                rows.append([*source_row[:4], cell, *source_row[4:]])
    return table(headers, rows)


FIG4_HEADERS = (
    "Sections",
    "Path",
    "Algorithm",
    "Hz",
    "PDQ Hz / this",
    "paper PDQ/IJ",
    "Iterations",
    "Evaluations",
    "p99 / us",
    "Tip mean / mm",
    "Outcome",
)


def fig4_table(results: PaperResults) -> str:
    """Fig. 4's data and beyond: PDQ and every baseline per robot and path, same run: frequency,
    PDQ's frequency over it, iterations and evaluations per step, p99, tip error, outcome."""
    rows = []
    for n in results.config.sections:
        for path in PLAN_PATHS:
            pdq = find(results, n, path, PDQ)
            if pdq is None:
                continue
            for variant in (PDQ, *BASELINES):
                s = find(results, n, path, variant)
                if s is None or (
                    variant == PDQ and all(find(results, n, path, b) is None for b in BASELINES)
                ):
                    continue
                paper = None
                if variant == IJ and n == ref.PAPER_SECTIONS and path in ref.TABLE_I:
                    paper = ref.TABLE_I[path].frequency_hz / ref.TABLE_II[path].frequency_hz
                rows.append(
                    [
                        str(n),
                        path,
                        s.algorithm,
                        fmt(s.frequency_hz, True),
                        DASH if variant == PDQ else fmt(ratio(pdq.frequency_hz, s.frequency_hz)),
                        fmt(paper),
                        fmt(s.iterations_mean),
                        fmt(s.evaluations_mean),
                        fmt(s.step_us_p99),
                        fmt(s.tip_error_mm_mean),
                        s.outcome,
                    ]
                )
    return table(FIG4_HEADERS, rows)


def _primitive_pdq(results: PaperResults, sections: int) -> list[Summary]:
    found = [find(results, sections, p, PDQ) for p in ref.PAPER_PATH_ORDER]
    return [s for s in found if s is not None]


def fig4_statements_table(results: PaperResults) -> str:
    """The numbers the paper's text gives about Fig. 4, beside ours."""
    rows = []
    six = _primitive_pdq(results, 6)
    if six:
        tip = sum(s.tip_error_mm_mean for s in six) / len(six)
        freq = sum(s.frequency_hz for s in six) / len(six)
        rows.append(
            [
                "6 sections, PDQ mean tip error / mm (4 primitive paths)",
                fmt(tip),
                fmt(ref.FIG4_SIX_SECTION_PDQ_MEAN_TIP_ERROR_MM),
                fmt(ratio(tip, ref.FIG4_SIX_SECTION_PDQ_MEAN_TIP_ERROR_MM)),
            ]
        )
        rows.append(
            [
                "6 sections, PDQ mean frequency / Hz (4 primitive paths)",
                fmt(freq, True),
                fmt(ref.FIG4_SIX_SECTION_PDQ_MEAN_FREQUENCY_HZ, True),
                fmt(ratio(freq, ref.FIG4_SIX_SECTION_PDQ_MEAN_FREQUENCY_HZ)),
            ]
        )
    found = [find(results, n, "square", PDQ) for n in (5, 6)]
    squares = [s for s in found if s is not None]
    if squares:
        worst = max(s.tip_error_mm_mean for s in squares)
        rows.append(
            [
                "5-6 sections, PDQ square path mean tip error / mm (paper: the largest)",
                fmt(worst),
                fmt(ref.FIG4_PDQ_MAX_MEAN_TIP_ERROR_MM),
                fmt(ratio(worst, ref.FIG4_PDQ_MAX_MEAN_TIP_ERROR_MM)),
            ]
        )
    return table(["Statement", OURS, PAPER, RATIO], rows)


def detail_table(results: PaperResults, sections: int) -> str:
    """Every measured figure of one robot: the complete Tables I-IV layout for any section count."""
    headers = [
        "Path",
        "Algorithm",
        "Constraint",
        "Hz (median)",
        "Hz (min)",
        "p50 / us",
        "p99 / us",
        "max / us",
        "Tip mean / mm",
        "Tip max / mm",
        "Pitch / rad",
        "Yaw / rad",
        "Roll / rad",
        "Orient. max / rad",
        "SBS² / rad²",
        "SBS² w/o step 1 / rad²",
        "SBS Eq. 14 / rad",
        "Iterations",
        "Evaluations",
        "Runs",
        "Outcome",
    ]
    rows = []
    for path in PLAN_PATHS:
        for variant in VARIANTS:
            s = find(results, sections, path, variant)
            if s is None:
                continue
            rows.append(
                [
                    path,
                    s.algorithm,
                    s.constraint,
                    fmt(s.frequency_hz, True),
                    fmt(s.frequency_hz_min, True),
                    fmt(s.step_us_p50),
                    fmt(s.step_us_p99),
                    fmt(s.step_us_max),
                    fmt(s.tip_error_mm_mean),
                    fmt(s.tip_error_mm_max),
                    fmt(s.pitch_rad),
                    fmt(s.yaw_rad),
                    fmt(s.roll_rad),
                    fmt(s.orientation_rad_max),
                    fmt(s.sbs_squared),
                    fmt(s.sbs_squared_without_first_step),
                    fmt(s.sbs_eq14),
                    fmt(s.iterations_mean),
                    fmt(s.evaluations_mean),
                    str(s.repetitions),
                    s.outcome,
                ]
            )
    return table(headers, rows)


def spikes_table(results: PaperResults) -> str:
    """Solve-time spikes per path and variant of the plotted robot (``spikes.py``)."""
    headers = [
        "Path",
        "Algorithm",
        "Constraint",
        "Runs",
        "Steps",
        "Spikes",
        "per 1000 steps",
        "Median interval / ms",
        "Max / us",
        "Time in spikes / %",
        "Same steps, other runs / us",
    ]
    rows = []
    for (_n, path, algorithm, constraint), group in results.groups.items():
        stats = spike_stats(group.timed_runs())
        rows.append(
            [
                path,
                algorithm,
                constraint,
                str(stats.runs),
                str(stats.steps),
                str(stats.spikes),
                fmt(stats.per_1000_steps),
                fmt(stats.interval_ms),
                fmt(stats.max_us),
                fmt(100.0 * stats.time_share),
                fmt(stats.elsewhere_us),
            ]
        )
    return table(headers, rows)
