"""The report folder of `pdq-bench paper`: report.md, runs.csv, results.json, run_info.json, PNGs.

* ``report.md``: Tables I-IV and the data of Fig. 4, ours beside the paper's with the ratio,
  the targets of issue 3 with what was measured, the same tables for every robot run, and every
  choice the paper left open.
* ``runs.csv``: one row per run (every repetition of every method, path and robot).
* ``results.json``: a list of records, one per (method, sections, path, constraint), with the
  fields of ``evaluation.Summary`` and the paper's values where it has them (``paper``).
* ``run_info.json``: configuration, machine, solver build times and the Fig. 3 map.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict
from pathlib import Path

from pdqik.bench.paper import reference as ref
from pdqik.bench.paper import tables as rt
from pdqik.bench.paper.plan import COMPLEX, COMPLEX_AIM_AT_L, IJ, PDQ, PaperResults
from pdqik.bench.paper.text import choices_section, header_section, targets_section

REPORT_NAME, CSV_NAME, JSON_NAME, INFO_NAME = "report.md", "runs.csv", "results.json", "run_info.json"


def _finite_or_none(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _paper_row(summary) -> dict | None:
    if summary.sections != ref.PAPER_SECTIONS:
        return None
    if (
        summary.path in (COMPLEX, COMPLEX_AIM_AT_L)
        and summary.method == "pdq"
        and summary.constraint == "subtraction"
    ):
        row: ref.PaperRow | None = ref.TABLE_III["complex"]
    else:
        row = ref.table_for(summary.method, summary.constraint).get(summary.path)
    return asdict(row) if row else None


def result_records(results: PaperResults) -> list[dict]:
    """results.json: one record per summary, non-finite numbers as null, plus the paper's row."""
    records = []
    for summary in results.summaries:
        record = {k: _finite_or_none(v) for k, v in asdict(summary).items()}
        record["paper"] = _paper_row(summary)
        records.append(record)
    return records


def write_csv(results: PaperResults, target: Path) -> None:
    """runs.csv: every run, columns in RunRecord order."""
    with target.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(
            handle, fieldnames=list(results.runs[0].field_names()) if results.runs else []
        )
        writer.writeheader()
        for run in results.runs:
            writer.writerow(asdict(run))


def run_info(results: PaperResults) -> dict:
    """run_info.json: what was run, where, how long it took, and the Fig. 3 map."""
    config = asdict(results.config)
    info = {
        "config": config,
        "machine": results.machine,
        "elapsed_s": results.elapsed_s,
        "solver_build_or_load_s": {str(k): v for k, v in results.build_seconds.items()},
        "solver_keys": {str(k): v for k, v in results.solver_keys.items()},
    }
    density = results.density
    if density is not None:
        info["fig3_density"] = {
            "sections": density.sections,
            "z_mm": density.z_mm,
            "starts": density.starts,
            "x_mm": density.x_mm.tolist(),
            "y_mm": density.y_mm.tolist(),
            "distinct_feasible_solutions": density.counts.tolist(),
            "sampled_configurations": density.configurations.tolist(),
            "pose_reach_mm": density.pose_reach_mm,
            "position_reach_mm": density.position_reach_mm,
            "seconds": density.seconds,
        }
    return info


def _paper_tables(results: PaperResults) -> list[str]:
    n = ref.PAPER_SECTIONS
    if n not in results.config.sections:
        return ["(The 3-section robot was not run, so Tables I-IV have no rows of ours.)"]
    return [
        "## Table I: three sections, PDQ (subtraction, Eq. 12)",
        "",
        rt.paper_table(results, PDQ, ref.TABLE_I),
        "",
        "## Table II: three sections, pseudo-inverse Jacobian (IJ)",
        "",
        rt.paper_table(results, IJ, ref.TABLE_II),
        "",
        "## Table III: three sections, PDQ on the complex path",
        "",
        f"`{COMPLEX}` is the report's complex path (tip z axis pointing away from the base "
        f"origin); `{COMPLEX_AIM_AT_L}` follows the paper's wording (pointing at (0, 0, L)); both "
        "are compared with the paper's single row. See *Choices*.",
        "",
        rt.complex_table(results),
        "",
        "## Table IV: three sections, PDQ subtraction (Eq. 12) vs division (Eq. 16)",
        "",
        "Frequency change = (division - subtraction) / subtraction, both from the same run "
        "(repetitions interleaved).",
        "",
        rt.division_table(results),
        "",
    ]


def _fig4_section(results: PaperResults) -> list[str]:
    lines = [
        "## Fig. 4 data: PDQ vs IJ per robot and path (same run)",
        "",
        "The paper's Fig. 4 bar heights are not given in its text, so no paper value is "
        "printed per bar; only the figure's stated facts are, below. `paper PDQ/IJ` is from "
        "Tables I and II. Frequency: median over repetitions; p99: median over repetitions "
        "of each run's 99th-percentile solve time.",
        "",
        rt.pdq_vs_ij_table(results),
        "",
        "What the paper's text states about Fig. 4:",
        "",
    ]
    lines += [f"- {s}" for s in ref.FIG4_STATEMENTS]
    lines += ["", rt.fig4_statements_table(results), ""]
    return lines


def _per_robot_sections(results: PaperResults) -> list[str]:
    lines = [
        "## Every figure, per robot (Tables I-IV layout for 3 to 12 sections)",
        "",
        "The paper stops at 6 sections (Fig. 4); rows for more sections extend it. Hz: "
        "Eq. 13 per run, median (and minimum) over runs; p50/p99: medians over runs of "
        "each run's per-step percentile; max: the slowest step of all runs.",
        "",
    ]
    for n in results.config.sections:
        lines += [f"### {n} sections ({n} x 55 mm, L = {55 * n} mm)", "", rt.detail_table(results, n), ""]
    return lines


def markdown(results: PaperResults, plot_files: list[Path]) -> str:
    """The whole report.md text."""
    parts = header_section(results)
    parts += targets_section(results)
    parts += _paper_tables(results)
    parts += _fig4_section(results)
    parts += _per_robot_sections(results)
    parts += choices_section(results)
    if plot_files:
        parts += ["## Plots", ""] + [f"![{p.stem}]({p.name})" for p in plot_files] + [""]
    return "\n".join(parts) + "\n"


def write_report(results: PaperResults, out_dir: Path, plots: bool = True) -> list[Path]:
    """Writes the report folder; returns the files written.

    Raises:
        plots.PlotError: ``plots`` is True and matplotlib is not installed.
        OSError: the folder cannot be written.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    plot_files: list[Path] = []
    if plots:
        from pdqik.bench.paper.plots import plot_all

        plot_files = plot_all(results, out_dir)
        written += plot_files
    for name, text in (
        (REPORT_NAME, markdown(results, plot_files)),
        (JSON_NAME, json.dumps(result_records(results), indent=1)),
        (INFO_NAME, json.dumps(run_info(results), indent=1, default=str)),
    ):
        (out_dir / name).write_text(text, encoding="utf-8")
        written.append(out_dir / name)
    write_csv(results, out_dir / CSV_NAME)
    written.append(out_dir / CSV_NAME)
    return written
