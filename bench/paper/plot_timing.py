"""Solve times along each run and their distribution, per path (the robot of ``plot_sections``).

* Trace: every PDQ step of the first repetition against the run's own clock (``spikes.py``),
  log scale, spikes (over ``SPIKE_FACTOR`` x the median) marked: the tables' max is one of them.
* CDF: every step of every repetition, per variant, on a log time axis and a logit probability
  axis, so that the median and the tail of one step in ten thousand are both readable.
"""

from __future__ import annotations

import math

import numpy as np

from pdqik.bench.paper.plan import PDQ, PLAN_PATHS, PaperResults, plot_sections, variants_for
from pdqik.bench.paper.plotting import VARIANT_STYLE, logit_axis, plain_log_ticks, pyplot
from pdqik.bench.paper.spikes import SPIKE_FACTOR, run_clock_ms, spike_mask, spike_stats
from pdqik.bench.paper.tables import fmt

CDF_POINTS = 2000  # ranks drawn per curve, spread evenly on the logit axis


def _grid(plt, count: int):
    rows = (count + 1) // 2
    fig, axes = plt.subplots(rows, 2, figsize=(12, 3.3 * rows), squeeze=False, layout="constrained")
    for ax in axes.flat[count:]:
        ax.set_visible(False)
    return fig, list(axes.flat)


def _paths(results: PaperResults, n: int) -> list[str]:
    return [p for p in PLAN_PATHS if (n, p, *PDQ) in results.groups]


def _trace_panel(ax, group) -> None:
    runs = group.timed_runs()
    times, wall = runs[0]
    clock, mask = run_clock_ms(times, wall), spike_mask(times)
    ax.plot(clock, times, ".", ms=1.5, color=VARIANT_STYLE[PDQ][0], rasterized=True)
    ax.plot(clock[mask], times[mask], "o", ms=4, mfc="none", color="tab:red")
    ax.set_yscale("log")
    plain_log_ticks(ax.yaxis)
    stats = spike_stats(runs)
    apart = (
        f"median {fmt(stats.interval_ms)} ms apart"
        if math.isfinite(stats.interval_ms)
        else "never two in one run"
    )
    ax.set_title(
        f"{group.label.path}: {int(mask.sum())} spikes in {times.size} steps (circled)\n"
        f"all {stats.runs} runs: {fmt(stats.per_1000_steps)} per 1000 steps, {apart}",
        fontsize=8,
    )
    ax.set_xlabel("time along the run / ms")
    ax.set_ylabel("solve time / us")


def _per_path_figure(results: PaperResults, panel, title: str):
    """One panel per path of the plotted robot: ``panel(ax, results, n, path)``; None without
    per-step data."""
    n = plot_sections(results.config)
    names = _paths(results, n)
    if not names:
        return None
    fig, axes = _grid(pyplot(), len(names))
    for ax, name in zip(axes, names, strict=False):
        panel(ax, results, n, name)
    fig.suptitle(title.format(n=n))
    return fig


def trace_figure(results: PaperResults):
    """The first PDQ repetition's solve time of every step, per path; None without per-step data."""
    return _per_path_figure(
        results,
        lambda ax, res, n, name: _trace_panel(ax, res.groups[(n, name, *PDQ)]),
        "PDQ solve time per step, first repetition ({n} sections); circled: over "
        f"{SPIKE_FACTOR:g} x the run's median (preemption, not the solve)",
    )


def cdf_points(step_us: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(times, probabilities) of the empirical CDF at ``CDF_POINTS`` ranks even on a logit axis.

    Probabilities are the plotting positions (i + 0.5) / N, never 0 or 1, so the logit axis holds
    the fastest and the slowest step.
    """
    data = np.sort(np.asarray(step_us, dtype=np.float64))
    size = data.size
    low, high = 0.5 / size, 1.0 - 0.5 / size
    logit = np.linspace(np.log(low / (1 - low)), np.log(high / (1 - high)), CDF_POINTS)
    ranks = np.unique(np.clip(np.round(size / (1 + np.exp(-logit)) - 0.5), 0, size - 1).astype(int))
    return data[ranks], (ranks + 0.5) / size


def _cdf_panel(ax, results: PaperResults, n: int, name: str) -> None:
    for variant in variants_for(name):
        group = results.groups.get((n, name, *variant))
        if group is None or not group.timed_runs():
            continue
        times = np.concatenate([t for t, _ in group.timed_runs()])
        x, p = cdf_points(times)
        colour, label = VARIANT_STYLE[variant]
        p50, p99 = np.percentile(times, [50, 99])
        ax.plot(
            x,
            p,
            color=colour,
            lw=1.2,
            label=f"{label}: p50 {p50:.3g}, p99 {p99:.3g}, max {times.max():.4g} us",
        )
    ax.set_xscale("log")
    plain_log_ticks(ax.xaxis)
    logit_axis(ax)
    ax.grid(True, which="major", lw=0.4, alpha=0.5)
    ax.set_title(f"{name}", fontsize=9)
    ax.set_xlabel("solve time / us")
    ax.set_ylabel("share of steps at most x")
    ax.legend(fontsize=7, loc="lower right")


def cdf_figure(results: PaperResults):
    """The solve times of every repetition, per path and variant; None without per-step data."""
    return _per_path_figure(
        results, _cdf_panel, "Solve-time CDF, every step of every repetition ({n} sections)"
    )
