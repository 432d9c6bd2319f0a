"""Fig. 4 of the paper: PDQ (blue) vs the paper's IJ (red) frequency and mean tip error per robot and
path, with the other two baselines (damped least squares, the SQP on the HTM model) beside them.

A bar whose run did not converge is hatched and marked DNC; the legend names that marking only
when the figure has such a bar.
"""

from __future__ import annotations

import math

import numpy as np

from pdqik.bench.paper.plan import BASELINES, PDQ, PaperResults
from pdqik.bench.paper.plotting import VARIANT_STYLE, pyplot
from pdqik.bench.paper.tables import find
from pdqik.common import target_paths as paths

SHOWN = (PDQ, *BASELINES)
WIDTH = 0.8 / len(SHOWN)


def _bar(ax, x: float, value: float, colour: str, converged: bool) -> None:
    ax.bar(
        x,
        value,
        width=0.95 * WIDTH,
        color=colour,
        hatch=None if converged else "//",
        edgecolor="white" if converged else "black",
    )
    if not converged:
        ax.annotate("DNC", (x, 0.0), xycoords=("data", "axes fraction"), rotation=90, fontsize=7, ha="center")


def _bars(ax, results: PaperResults, sections: int, field: str, log: bool) -> bool:
    """PDQ and baseline bars per primitive path; returns whether any of them did not converge.

    Frequencies use a linear axis from 0 so that bar heights compare honestly; tip errors span
    decades and use a log axis whose floor is a decade below the smallest bar.
    """
    names = paths.PRIMITIVE_PATH_NAMES
    shown, failed = [], False
    for k, variant in enumerate(SHOWN):
        offset = (k - 0.5 * (len(SHOWN) - 1)) * WIDTH
        for i, name in enumerate(names):
            s = find(results, sections, name, variant)
            if s is None:
                continue
            value = getattr(s, field)
            value = value if math.isfinite(value) and value > 0 else np.nan
            shown.append(value)
            failed |= not s.converged
            _bar(ax, i + offset, value, VARIANT_STYLE[variant][0], s.converged)
    ax.set_xticks(np.arange(len(names)), [n.replace("_", " ") for n in names], fontsize=8)
    finite = [v for v in shown if math.isfinite(v)]
    if log and finite:
        ax.set_yscale("log")
        ax.set_ylim(bottom=min(finite) / 10.0)
    elif finite:
        ax.set_ylim(bottom=0.0)
    return failed


def _legend(fig, plt, failed: bool) -> None:
    handles = [plt.Rectangle((0, 0), 1, 1, color=VARIANT_STYLE[v][0]) for v in SHOWN]
    labels = [VARIANT_STYLE[v][1] for v in SHOWN]
    if failed:
        handles.append(plt.Rectangle((0, 0), 1, 1, facecolor="white", edgecolor="black", hatch="//"))
        labels.append("did not converge (DNC)")
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), fontsize=8)


def fig4_figure(results: PaperResults, sections: tuple[int, ...]):
    """Fig. 4 for the robots ``sections``: frequency (top row) and mean tip error (bottom row)."""
    plt = pyplot()
    width = max(3.4 * len(sections) + 1.0, 7.0)  # wide enough for the title over one robot
    fig, axes = plt.subplots(2, len(sections), figsize=(width, 7.0), squeeze=False, layout="constrained")
    failed = False
    for col, n in enumerate(sections):
        letter = chr(ord("A") + n - 3) if 3 <= n <= 28 else str(n)
        failed |= _bars(axes[0, col], results, n, "frequency_hz", log=False)
        failed |= _bars(axes[1, col], results, n, "tip_error_mm_mean", log=True)
        axes[0, col].set_title(f"{letter}1: {n} sections, frequency / Hz", fontsize=9)
        axes[1, col].set_title(f"{letter}2: {n} sections, mean tip error / mm", fontsize=9)
    fig.suptitle("PDQ vs the IJ baselines, same run: median frequency and mean tip error")
    _legend(fig, plt, failed)
    return fig
