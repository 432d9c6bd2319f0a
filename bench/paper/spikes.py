"""Solve-time spikes: the rare steps, ten times the median and more, that set the tables' max.

A run's steps take a few microseconds each; now and then one takes a hundred or a thousand times
longer because the process was preempted (the machine's other work, the kernel's timer tick), not
because the solve was harder. The tables' ``max / us`` is such a step in nearly every row, so the
report shows how often they come and how far apart, from the per-step times of each run.

Where in time a step fell is estimated from the run's own clock: the cumulative solve time,
scaled to the loop's wall-clock time (the loop's own work, about a fifth of a step, is spread
evenly over the steps rather than measured per step, which would slow the timed loop).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

SPIKE_FACTOR = 10.0  # a spike takes longer than this many times the run's median step


@dataclass(frozen=True)
class SpikeStats:
    """Spikes of one or more runs of a variant along the same path.

    Attributes:
        runs: Runs pooled.
        steps: Steps of those runs.
        spikes: Steps longer than ``SPIKE_FACTOR`` x their run's median.
        per_1000_steps: ``spikes`` per 1000 steps.
        interval_ms: Median time between consecutive spikes of a run, ms (NaN below two).
        max_us: Longest step, us.
        time_share: Fraction of the runs' solve time spent in spikes.
        elsewhere_us: Median time of the spikes' path points in the *other* runs, us (NaN with
            one run): a few microseconds when the spike was the machine, not the solve.
    """

    runs: int
    steps: int
    spikes: int
    per_1000_steps: float
    interval_ms: float
    max_us: float
    time_share: float
    elsewhere_us: float


def run_clock_ms(step_us: np.ndarray, wall_s: float) -> np.ndarray:
    """(K,) estimated start of each step from the run's start, ms (module docstring)."""
    total_us = float(step_us.sum())
    scale = wall_s * 1e6 / total_us if total_us > 0 and math.isfinite(wall_s) else 1.0
    return (np.cumsum(step_us) - step_us) * scale * 1e-3


def spike_mask(step_us: np.ndarray) -> np.ndarray:
    """(K,) True for the steps of one run longer than ``SPIKE_FACTOR`` x its median."""
    return step_us > SPIKE_FACTOR * np.median(step_us) if step_us.size else np.zeros(0, dtype=bool)


def _elsewhere(runs: Sequence[np.ndarray], r: int, index: np.ndarray) -> list[float]:
    """The times of steps ``index`` of run ``r`` in every other run that reached them, us."""
    return [float(t[i]) for j, t in enumerate(runs) if j != r for i in index if i < t.size]


def spike_stats(runs: Sequence[tuple[np.ndarray, float]]) -> SpikeStats:
    """Pools the spikes of the runs of one variant: (per-step times / us, loop time / s) each."""
    times = [t for t, _ in runs if t.size]
    walls = [w for t, w in runs if t.size]
    masks = [spike_mask(t) for t in times]
    intervals, elsewhere = [], []
    for r, (t, wall, mask) in enumerate(zip(times, walls, masks, strict=True)):
        intervals += np.diff(run_clock_ms(t, wall)[mask]).tolist()
        elsewhere += _elsewhere(times, r, np.flatnonzero(mask))
    steps = sum(t.size for t in times)
    spikes = sum(int(m.sum()) for m in masks)
    total = sum(float(t.sum()) for t in times)
    return SpikeStats(
        runs=len(times),
        steps=steps,
        spikes=spikes,
        per_1000_steps=1000.0 * spikes / steps if steps else math.nan,
        interval_ms=float(np.median(intervals)) if intervals else math.nan,
        max_us=max((float(t.max()) for t in times), default=math.nan),
        time_share=sum(float(t[m].sum()) for t, m in zip(times, masks, strict=True)) / total
        if total > 0
        else math.nan,
        elsewhere_us=float(np.median(elsewhere)) if elsewhere else math.nan,
    )
