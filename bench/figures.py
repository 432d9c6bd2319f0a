"""Figures shared by the benchmarks' reports: percentiles of samples, on/off ratios, and
two results side by side."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def percentiles(samples_us: list[float] | np.ndarray) -> dict:
    """p50/p99/p99.9/max and count of samples, us (None figures when there are none)."""
    a = np.asarray(samples_us, dtype=float)
    if a.size == 0:
        return {"p50": None, "p99": None, "p999": None, "max": None, "count": 0}
    p50, p99, p999 = np.percentile(a, [50.0, 99.0, 99.9])
    return {
        "p50": float(p50),
        "p99": float(p99),
        "p999": float(p999),
        "max": float(a.max()),
        "count": int(a.size),
    }


def ratio(on: float | None, off: float | None) -> float | None:
    """on / off; 1.0 when both are 0; None when only off is 0 or a figure is missing."""
    if on is None or off is None:
        return None
    if off == 0:
        return 1.0 if on == 0 else None
    return on / off


_COMPARE_ROWS = (
    ("tick lateness", "tick_lateness_us", ("p50", "p99", "p999", "max")),
    ("receive-to-publish", "receive_to_publish_us", ("p50", "p99", "p999", "max")),
    ("round trip", "round_trip_us", ("p50", "p99", "p999", "max")),
    ("solve time", "solve_time_us", ("p50", "p99")),
)


def cell(value: float | None, fmt: str = "{:10.1f}") -> str:
    return fmt.format(value) if value is not None else f"{'n/a':>{len(fmt.format(0.0))}}"


def side_by_side(a: dict, b: dict, names: tuple[str, str]) -> list[str]:
    """Rows of two results, their figures and the ratio second / first."""
    lines = [f"  {'':<28}{names[0]:>10}{names[1]:>10}{names[1] + '/' + names[0]:>14}"]
    for label, key, quantiles in _COMPARE_ROWS:
        for q in quantiles:
            x, y = a[key][q], b[key][q]
            name = f"{label} {q.replace('p999', 'p99.9')} us"
            lines.append(f"  {name:<28}{cell(x)}{cell(y)}{cell(ratio(y, x), '{:14.2f}')}")
    for label, key in (
        ("deadline misses", "missed"),
        ("superseded", "superseded"),
        ("lost", "lost"),
        ("answered", "answered"),
    ):
        x, y = a["targets"][key], b["targets"][key]
        lines.append(f"  {label:<28}{x:10d}{y:10d}{cell(ratio(y, x), '{:14.2f}')}")
    return lines


def write_figures(path: Path | None, figures: object) -> None:
    """Writes ``figures`` as indented JSON to ``path`` (its folder made); nothing when None."""
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(figures, indent=2) + "\n", encoding="utf-8")
