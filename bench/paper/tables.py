"""Markdown tables of the paper's evaluation: ours beside the paper's values, with the ratio.

Every comparison row comes in three: ``ours``, ``paper`` and ``ours/paper``. Cells hold plain
numbers (``%.3g``, frequencies as integers) so that they can be read back; a cell the paper has
no value for holds ``DASH``. A number that is not finite is printed as ``nan`` and never hidden.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

from pdqik.bench.paper import reference as ref
from pdqik.bench.paper.evaluation import Summary
from pdqik.bench.paper.plan import COMPLEX, COMPLEX_AIM_AT_L, DIV, IJ, PDQ, PLAN_PATHS, PaperResults

DASH = "–"  # the paper gives no value here
OURS, PAPER, RATIO = "ours", "paper", "ours/paper"
METRICS = ("frequency_hz", "tip_error_mm", "pitch_rad", "yaw_rad", "roll_rad", "sbs")
METRIC_HEADERS = ("Frequency / Hz", "Tip error / mm", "Pitch / rad", "Yaw / rad", "Roll / rad", "SBS")
_SUMMARY_FIELD = {"tip_error_mm": "tip_error_mm_mean"}  # our name for the paper's mean tip error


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
    """The summary of one (sections, path, method, constraint), or None when not run."""
    for s in results.summaries:
        if (s.sections, s.path, s.method, s.constraint) == (sections, path, *variant):
            return s
    return None


def values_of(summary: Summary) -> dict[str, float]:
    """The paper's six metrics from one of our summaries."""
    return {m: float(getattr(summary, _SUMMARY_FIELD.get(m, m))) for m in METRICS}


def mean_values(summaries: Sequence[Summary]) -> dict[str, float]:
    """The tables' "Mean" row: the plain mean over paths of each metric, as the paper does."""
    return {m: sum(values_of(s)[m] for s in summaries) / len(summaries) for m in METRICS}


def triple(label: Sequence[str], ours: dict[str, float], paper: ref.PaperRow | None) -> list[list[str]]:
    """The ours / paper / ratio rows of one comparison, after the leading ``label`` cells."""
    paper_values = {m: getattr(paper, m) for m in METRICS} if paper else {}
    rows = [[*label, OURS] + [fmt(ours[m], m == "frequency_hz") for m in METRICS]]
    rows.append([*label, PAPER] + [fmt(paper_values.get(m), m == "frequency_hz") for m in METRICS])
    rows.append([*label, RATIO] + [fmt(ratio(ours[m], paper_values.get(m))) for m in METRICS])
    return rows


def paper_table(
    results: PaperResults,
    variant: tuple[str, str],
    paper: dict[str, ref.PaperRow],
    sections: int = ref.PAPER_SECTIONS,
) -> str:
    """Table I (PDQ) or II (IJ): the four primitive paths and their mean, beside the paper."""
    rows, found = [], []
    for path in ref.PAPER_PATH_ORDER:
        summary = find(results, sections, path, variant)
        if summary is not None:
            found.append(summary)
            rows += triple([path], values_of(summary), paper.get(path))
    if found:
        rows += triple([ref.MEAN], mean_values(found), paper.get(ref.MEAN))
    return table(["Path", "Source", *METRIC_HEADERS], rows)


def complex_table(results: PaperResults, sections: int = ref.PAPER_SECTIONS) -> str:
    """Table III: PDQ on the complex path (both aims), beside the paper's single row."""
    rows = []
    for path in (COMPLEX, COMPLEX_AIM_AT_L):
        summary = find(results, sections, path, PDQ)
        if summary is not None:
            rows += triple([path], values_of(summary), ref.TABLE_III["complex"])
    return table(["Path", "Source", *METRIC_HEADERS], rows)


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
            for source_row in triple([path, name], values_of(summary), paper):
                source = source_row[2]
                cell = {OURS: fmt(change), PAPER: fmt(paper_change), RATIO: DASH}[source]
                rows.append([*source_row[:4], cell, *source_row[4:]])
    return table(headers, rows)


def pdq_vs_ij_table(results: PaperResults) -> str:
    """Fig. 4's data and beyond: PDQ and IJ frequency and tip error per robot and path, same run."""
    headers = [
        "Sections",
        "Path",
        "PDQ Hz",
        "IJ Hz",
        "PDQ/IJ",
        "paper PDQ/IJ",
        "PDQ p99 / us",
        "IJ p99 / us",
        "PDQ tip / mm",
        "IJ tip / mm",
        "PDQ outcome",
        "IJ outcome",
    ]
    rows = []
    for n in results.config.sections:
        for path in PLAN_PATHS:
            pdq, ij = find(results, n, path, PDQ), find(results, n, path, IJ)
            if pdq is None or ij is None:
                continue
            paper = None
            if n == ref.PAPER_SECTIONS and path in ref.TABLE_I:
                paper = ref.TABLE_I[path].frequency_hz / ref.TABLE_II[path].frequency_hz
            rows.append(
                [
                    str(n),
                    path,
                    fmt(pdq.frequency_hz, True),
                    fmt(ij.frequency_hz, True),
                    fmt(ratio(pdq.frequency_hz, ij.frequency_hz)),
                    fmt(paper),
                    fmt(pdq.step_us_p99),
                    fmt(ij.step_us_p99),
                    fmt(pdq.tip_error_mm_mean),
                    fmt(ij.tip_error_mm_mean),
                    pdq.outcome,
                    ij.outcome,
                ]
            )
    return table(headers, rows)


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
        "Method",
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
        "SBS",
        "SBS along path",
        "Iterations",
        "Runs",
        "Outcome",
    ]
    rows = []
    for path in PLAN_PATHS:
        for variant in (PDQ, IJ, DIV):
            s = find(results, sections, path, variant)
            if s is None:
                continue
            rows.append(
                [
                    path,
                    s.method,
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
                    fmt(s.sbs),
                    fmt(s.sbs_along_path),
                    fmt(s.iterations_mean),
                    str(s.repetitions),
                    s.outcome,
                ]
            )
    return table(headers, rows)
