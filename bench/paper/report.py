"""The report folder of `pdq-bench paper`: report.md, runs.csv, results.json, run_info.json, plots.

* ``report.md``: Tables I-IV and the data of Fig. 4, ours beside the paper's with the ratio,
  the targets with what was measured, whether the paper's ~10x over its IJ holds for compiled
  code and why (``ij_claim.py``, from the records of results.json), the same tables for every
  robot run, the solve-time
  spikes, the raw data's keys, every choice the paper left open, and the plots.
* ``runs.csv``: one row per run (every repetition of every algorithm, path and robot).
* ``results.json``: a list of records, one per (algorithm, sections, path, constraint), with the
  fields of ``summary.Summary`` (``algorithm``: ``sqp-dq``, ``sqp-htm``, ``pinv-jacobian`` or
  ``dls-jacobian``; iterations and evaluations per step), the run's ``step_mm``,
  ``sbs_compared`` (the SBS field compared with the paper's) and the paper's values where it has
  them (``paper``, with ``sbs_at_step``: its SBS scaled to this run's step, ``sbs.paper_at_step``).
* ``run_info.json``: configuration, command, machine, solver build times and the Fig. 3 maps.
* ``raw/``: the per-step data of every run (``rawdata.py``), written while the runs go.
* PNG and SVG plots (``plots.py``).
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict
from pathlib import Path

from pdqik.bench.paper import reference as ref
from pdqik.bench.paper import sbs
from pdqik.bench.paper import tables as rt
from pdqik.bench.paper.captions import plots_section
from pdqik.bench.paper.ij_claim import claim_section
from pdqik.bench.paper.plan import (
    COMPLEX,
    COMPLEX_AIM_AT_L,
    DLS,
    IJ,
    PDQ,
    SQP_HTM,
    PaperResults,
    plot_sections,
)
from pdqik.bench.paper.rawdata import RAW_DIR_NAME, describe
from pdqik.bench.paper.text import choices_section, header_section, targets_section
from pdqik.server.core import algorithms as alg

REPORT_NAME, CSV_NAME, JSON_NAME, INFO_NAME = "report.md", "runs.csv", "results.json", "run_info.json"


def _finite_or_none(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _paper_row(summary, step_mm: float) -> dict | None:
    if summary.sections != ref.PAPER_SECTIONS:
        return None
    if summary.path in (COMPLEX, COMPLEX_AIM_AT_L) and (summary.algorithm, summary.constraint) == PDQ:
        row: ref.PaperRow | None = ref.TABLE_III["complex"]
    else:
        row = ref.table_for(summary.algorithm, summary.constraint).get(summary.path)
    return {**asdict(row), "sbs_at_step": sbs.paper_at_step(row.sbs, step_mm)} if row else None


def result_records(results: PaperResults) -> list[dict]:
    """results.json: one record per summary, non-finite numbers as null, plus the paper's row."""
    records = []
    step = results.config.step_mm
    for summary in results.summaries:
        record = {k: _finite_or_none(v) for k, v in asdict(summary).items()}
        record["step_mm"] = step
        record["sbs_compared"] = sbs.compared_field(summary.path)
        record["paper"] = _paper_row(summary, step)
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
        "command": results.command,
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
            "feasible_orientations": density.orientations.tolist(),
            "orientation_directions": density.directions,
            "orientation_cone_deg": density.cone_deg,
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
        rt.sbs_note(results.config.step_mm),
        "",
        "## Table I: three sections, PDQ (subtraction, Eq. 12)",
        "",
        rt.paper_table(results, PDQ, ref.TABLE_I),
        "",
        "## Table II: three sections, pseudo-inverse Jacobian (IJ)",
        "",
        f"The paper's IJ is `{alg.PINV_JACOBIAN}` ({alg.DESCRIPTIONS[alg.PINV_JACOBIAN]}), compared "
        f"with Table II; `{alg.DLS_JACOBIAN}` ({alg.DESCRIPTIONS[alg.DLS_JACOBIAN]}) and "
        f"`{alg.SQP_HTM}` ({alg.DESCRIPTIONS[alg.SQP_HTM]}) follow each path, ours only.",
        "",
        rt.paper_table(results, IJ, ref.TABLE_II, others=(DLS, SQP_HTM)),
        "",
        "## Table III: three sections, PDQ on the complex path",
        "",
        f"`{COMPLEX}` is this report's complex path, the tip z axis pointing away from the base "
        f"origin; `{COMPLEX_AIM_AT_L}` follows the paper's wording, pointing at (0, 0, L). Both "
        "are compared with the paper's single row; see *Choice: the complex path's orientation*.",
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
        "printed per bar; only the figure's stated facts are, below. Per robot and path, PDQ "
        f"(`{alg.SQP_DQ}`) and each baseline: the paper's IJ (`{alg.PINV_JACOBIAN}`), "
        f"`{alg.DLS_JACOBIAN}` and `{alg.SQP_HTM}`. `paper PDQ/IJ` is from Tables I and II. "
        "Frequency: median over repetitions; iterations and evaluations: per step, mean over "
        "the path and the repetitions; p99: median over repetitions of each run's "
        "99th-percentile solve time.",
        "",
        rt.fig4_table(results),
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


def _spikes_section(results: PaperResults) -> list[str]:
    if not results.groups:
        return []
    return [
        f"## Solve-time spikes ({plot_sections(results.config)} sections)",
        "",
        "The `max / us` of nearly every row is a spike: a rare step that takes ten times the "
        "run's median and more because the process was preempted (the machine's other work, the "
        "kernel's timer tick), not because the solve was harder. Spikes are counted over all "
        "repetitions; the interval is the median time between consecutive spikes of a run (a "
        "steady interval is a periodic cause); the last column is the median time of the same "
        "path points in the other repetitions, which the same solve takes there. See "
        "`solve_time_trace` and `solve_time_cdf` under *Plots*.",
        "",
        rt.spikes_table(results),
        "",
    ]


def markdown(results: PaperResults, plot_files: list[Path]) -> str:
    """The whole report.md text."""
    parts = header_section(results)
    parts += targets_section(results)
    parts += claim_section(result_records(results))
    parts += _paper_tables(results)
    parts += _fig4_section(results)
    parts += _spikes_section(results)
    parts += _per_robot_sections(results)
    parts += describe(results.raw_files, RAW_DIR_NAME) if results.raw_files else []
    parts += choices_section(results)
    parts += plots_section(plot_files)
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
