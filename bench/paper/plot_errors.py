"""Tip and orientation error along each path, every step, per variant (the first repetition;
the others repeat it, ``rawdata.py``), with the feasibility thresholds."""

from __future__ import annotations

import numpy as np

from pdqik.bench.paper.plan import PDQ, PLAN_PATHS, PaperResults, plot_sections, variants_for
from pdqik.bench.paper.plotting import VARIANT_STYLE, log_axis, pyplot


def _series(group, key: str) -> np.ndarray:
    values = group.first[key]
    return values.max(axis=1) if values.ndim == 2 else values  # orientation: the largest angle


def _panel(ax, results: PaperResults, n: int, name: str, key: str, threshold: float) -> None:
    for variant in variants_for(name):
        group = results.groups.get((n, name, *variant))
        if group is None or not group.first:
            continue
        values = _series(group, key)
        progress = 100.0 * np.arange(values.size) / max(group.runs["status"].shape[1] - 1, 1)
        colour, label = VARIANT_STYLE[variant]
        ax.plot(progress, values, color=colour, lw=0.7, label=label, rasterized=True)
    ax.axhline(threshold, color="0.3", ls="--", lw=0.8, label="feasibility threshold")
    log_axis(ax)
    ax.set_xlim(0.0, 100.0)
    ax.set_xlabel("position along the path / %")


def errors_figure(results: PaperResults):
    """Per path (rows): tip error (left) and the largest of |pitch|, |yaw|, |roll| (right); None
    without per-step data."""
    n = plot_sections(results.config)
    names = [p for p in PLAN_PATHS if (n, p, *PDQ) in results.groups]
    if not names:
        return None
    opts = results.config.evaluation
    plt = pyplot()
    fig, axes = plt.subplots(
        len(names), 2, figsize=(12, 2.5 * len(names)), squeeze=False, layout="constrained"
    )
    for row, name in zip(axes, names, strict=True):
        _panel(row[0], results, n, name, "tip_error_mm", opts.feasible_tip_mm)
        _panel(row[1], results, n, name, "orientation_error_rad", opts.feasible_orientation_rad)
        row[0].set_title(f"{name}: tip error / mm", fontsize=9)
        row[1].set_title(f"{name}: largest of |pitch|, |yaw|, |roll| / rad", fontsize=9)
    handles, labels = max((ax.get_legend_handles_labels() for ax in axes.flat), key=lambda hl: len(hl[0]))
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), fontsize=8)
    fig.suptitle(
        f"Errors along each path, every step, first repetition ({n} sections); dashed: feasible up to "
        f"{opts.feasible_tip_mm:g} mm and {opts.feasible_orientation_rad:g} rad"
    )
    return fig
