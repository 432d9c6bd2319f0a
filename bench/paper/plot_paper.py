"""Our values against the paper's, bars side by side, for the 3-section robot (Tables I-III).

One figure per method: PDQ (Table I, and Table III for the complex path) and IJ (Table II). Each
panel is one metric on a log axis (ours and the paper's differ by decades), with ours/paper
printed over each pair. SBS is our SBS² (without the first step on paths that start on the Z
axis) against the paper's value scaled to this run's step (``sbs.py``).
"""

from __future__ import annotations

import math

import numpy as np

from pdqik.bench.paper import reference as ref
from pdqik.bench.paper import sbs
from pdqik.bench.paper.plan import COMPLEX, PDQ, PaperResults
from pdqik.bench.paper.plotting import PAPER_COLOUR, VARIANT_STYLE, log_axis, pyplot, ratio_label
from pdqik.bench.paper.sbs_text import compared
from pdqik.bench.paper.tables import find, paper_values, values_of

PANELS = (
    ("frequency_hz", "frequency / Hz"),
    ("tip_error_mm", "mean tip error / mm"),
    ("pitch_rad", "mean |pitch| / rad"),
    ("yaw_rad", "mean |yaw| / rad"),
    ("roll_rad", "mean |roll| / rad"),
    ("sbs", "SBS² / rad² (paper: scaled to this step)"),
)


def _pairs(results: PaperResults, variant: tuple[str, str], metric: str) -> list[tuple[str, float, float]]:
    """(path, ours, paper) for every path of the method's paper tables that was run."""
    n, step = ref.PAPER_SECTIONS, results.config.step_mm
    table = ref.table_for(*variant)
    rows = [(p, table[p]) for p in ref.PAPER_PATH_ORDER]
    if variant == PDQ:
        rows.append((COMPLEX, ref.TABLE_III["complex"]))
    pairs = []
    for path, row in rows:
        s = find(results, n, path, variant)
        if s is None:
            continue
        paper = paper_values(row, step)
        ours, theirs = (
            (compared(s), paper[sbs.SQUARED]) if metric == "sbs" else (values_of(s)[metric], paper[metric])
        )
        pairs.append((path, ours, theirs))
    return pairs


def _positive(value: float) -> float:
    return value if math.isfinite(value) and value > 0 else np.nan


def _panel(ax, pairs: list[tuple[str, float, float]], colour: str, title: str) -> None:
    x = np.arange(len(pairs))
    ours = np.array([_positive(o) for _, o, _ in pairs])
    theirs = np.array([_positive(t) for _, _, t in pairs])
    ax.bar(x - 0.2, ours, width=0.38, color=colour, label="ours")
    ax.bar(x + 0.2, theirs, width=0.38, color=PAPER_COLOUR, label="paper")
    log_axis(ax)
    for i in range(len(pairs)):
        if np.isfinite(ours[i]) and np.isfinite(theirs[i]):
            top = np.nanmax([ours[i], theirs[i]])
            ax.annotate(ratio_label(ours[i] / theirs[i]), (x[i], top), ha="center", va="bottom", fontsize=7)
    ax.set_xticks(x, [p.replace("_", " ") for p, _, _ in pairs], fontsize=8)
    ax.set_title(title, fontsize=9)
    ax.margins(y=0.15)


def paper_figure(results: PaperResults, variant: tuple[str, str]):
    """One method's metrics beside the paper's (3 sections); None when that robot was not run."""
    if not _pairs(results, variant, "frequency_hz"):
        return None
    plt = pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5), layout="constrained")
    colour, label = VARIANT_STYLE[variant]
    for ax, (metric, title) in zip(axes.flat, PANELS, strict=True):
        _panel(ax, _pairs(results, variant, metric), colour, title)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=2, fontsize=8)
    table = "Table I (complex: Table III)" if variant == PDQ else "Table II"
    fig.suptitle(
        f"{label}, 3 sections: this run (colour) against the paper's {table} (grey); x = ours / paper"
    )
    return fig
