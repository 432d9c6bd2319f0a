"""`pdq-bench loop --compare-rerun`: the loop benchmark with Rerun off and on, in pairs.

One pair is two runs of the loop benchmark (bench_loop.measure): the server with
``--rerun off``, and the server recording every frame to an .rrd file. ``--pairs N``
runs N pairs in alternating order (off-on, on-off, off-on, ...), so that a drift of the
machine during the invocation weighs on both sides alike, and pools them: percentiles
from the servers' summed histograms (not averages of percentiles), counts summed.

Why pairs: on the 2-vCPU development VM the tick lateness p99 of one 30 s run lies at
the knee of its distribution (0.5-4 % of the ticks are later than 2 us in 30 s runs, from
preemptions by Zenoh's threads, kernel threads and the hypervisor), so it moved by x2-x10
between runs of the same configuration; a single pair cannot tell a 10 % difference.

The verdict (issue 6's target): Rerun on within RERUN_TOLERANCE of Rerun off for the
pooled tick-lateness p99 and for the deadline misses per target sent, and no frame dropped.
Both ratios are judged on their point estimates. Misses are a few counts per run, so a
miss ratio over the tolerance is "not met" only when the excess is significant (one-sided
binomial test, ``miss_excess_p_value`` < SIGNIFICANCE) and "inconclusive" otherwise: the
counts cannot tell, and more pairs are needed; never "met". An even ``--pairs`` balances a
linear drift of the machine exactly.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from pdqik.bench.figures import cell, percentiles, ratio, side_by_side
from pdqik.bench.viewer import rerun_server_args, viewer_counts
from pdqik.common.statistics import histogram_exceedance, histogram_percentiles

#: Issue 6's target for --compare-rerun: Rerun on within this factor of Rerun off.
RERUN_TOLERANCE = 1.10
#: A miss excess with a p-value below this counts as real (one-sided binomial test).
SIGNIFICANCE = 0.05
MODES = ("off", "on")

Measure = Callable[[argparse.Namespace, Path, list[str]], tuple[dict, list[float]]]


def pair_order(index: int) -> tuple[str, str]:
    """Order of the two runs of pair ``index`` (0-based): off-on, on-off, off-on, ..."""
    return MODES if index % 2 == 0 else MODES[::-1]


def miss_excess_p_value(
    missed_on: int, sent_on: int, missed_off: int, sent_off: int, tolerance: float = RERUN_TOLERANCE
) -> float:
    """P(at least ``missed_on`` of the misses fall on the Rerun-on side) if its miss rate were
    exactly ``tolerance`` times that of Rerun off: the one-sided binomial test of the misses
    given their total. 1.0 when there is no miss (or nothing was sent on a side).
    """
    total = missed_on + missed_off
    if total == 0 or missed_on == 0 or sent_on <= 0 or sent_off <= 0:
        return 1.0
    p = tolerance * sent_on / (tolerance * sent_on + sent_off)
    log_p, log_q = math.log(p), math.log1p(-p)

    def log_term(k: int) -> float:  # in logs: thousands of misses overflow a float otherwise
        return (
            math.lgamma(total + 1)
            - math.lgamma(k + 1)
            - math.lgamma(total - k + 1)
            + k * log_p
            + (total - k) * log_q
        )

    return min(1.0, float(sum(math.exp(log_term(k)) for k in range(missed_on, total + 1))))


def _sum_dicts(dicts: list[dict]) -> dict:
    """Key-wise sums of dicts of numbers (non-numbers: the first run's value)."""
    out = dict(dicts[0])
    for key, value in out.items():
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            out[key] = sum(d.get(key, 0) for d in dicts)
    return out


def _pooled_percentiles(runs: list[dict], key: str) -> dict:
    """Percentiles of histogram ``key`` of all runs; None figures when a run has none (the
    echo process): never one run's figures under a pooled name."""
    hists = [r["histograms"][key] for r in runs if key in r.get("histograms", {})]
    if len(hists) != len(runs):
        return percentiles([])
    return histogram_percentiles(hists).as_dict()


def pool(runs: list[dict], round_trips_us: list[list[float]]) -> dict:
    """The runs of one side as a single loop-benchmark result (same keys, pooled figures)."""
    if len(runs) == 1:
        return runs[0]
    first, srv = runs[0], [r["server"] for r in runs]
    rt: np.ndarray | list[float] = (
        np.concatenate([np.asarray(x, float) for x in round_trips_us]) if round_trips_us else []
    )
    pooled = {
        **first,
        "seconds": sum(r["seconds"] for r in runs),
        "runs": len(runs),
        "tick_lateness_us": _pooled_percentiles(runs, "tick_lateness"),
        "tick_lateness_serving_us": _pooled_percentiles(runs, "tick_lateness_serving"),
        "receive_to_publish_us": _pooled_percentiles(runs, "receive_to_publish"),
        "solve_time_us": _pooled_percentiles(runs, "solve_time"),
        "round_trip_us": percentiles(rt),
        "ticks_later_than_us": _sum_dicts([r["ticks_later_than_us"] for r in runs]),
        "serving_ticks_later_than_us": _sum_dicts([r["serving_ticks_later_than_us"] for r in runs]),
        "late_ticks": {
            **_sum_dicts([r["late_ticks"] for r in runs]),
            "threshold_us": first["late_ticks"]["threshold_us"],
        },
        "targets": _sum_dicts([r["targets"] for r in runs]),
        "misses_by_cause": _sum_dicts([r["misses_by_cause"] for r in runs]),
        "server": {
            **_sum_dicts(srv),
            "counters": _sum_dicts([s["counters"] for s in srv]),
            "gc": _sum_dicts([s["gc"] for s in srv]),
            "exit_code": max(s["exit_code"] for s in srv),
            "stop_s": max(s["stop_s"] for s in srv),
        },
        "viewer": {
            **_sum_dicts([r["viewer"] for r in runs]),
            "error": next((r["viewer"].get("error") for r in runs if r["viewer"].get("error")), None),
        },
        "machine": {**first["machine"], "loadavg_after": runs[-1]["machine"]["loadavg_after"]},
    }
    pooled.pop("histograms", None)
    return pooled


def _rate_ratio(on: dict, off: dict, key: str) -> float | None:
    a, b = on["targets"], off["targets"]
    return ratio(a[key] / max(1, a["sent"]), b[key] / max(1, b["sent"]))


def judge(off: dict, on: dict, frames_dropped: int) -> dict:
    """The target's verdict: ratios, the misses' p-value, what failed and what the counts
    cannot tell (``verdict``: "met", "not met" or "inconclusive")."""
    tick = ratio(on["tick_lateness_us"]["p99"], off["tick_lateness_us"]["p99"])
    missed = _rate_ratio(on, off, "missed")
    p_value = miss_excess_p_value(
        on["targets"]["missed"], on["targets"]["sent"], off["targets"]["missed"], off["targets"]["sent"]
    )
    fails: list[str] = []
    unresolved: list[str] = []
    if tick is None or tick > RERUN_TOLERANCE:
        fails.append(f"tick lateness p99 x{tick:.2f}" if tick is not None else "tick lateness p99 n/a")
    if missed is None or missed > RERUN_TOLERANCE:
        text = f"misses {off['targets']['missed']} -> {on['targets']['missed']} (p = {p_value:.3f})"
        (fails if p_value < SIGNIFICANCE else unresolved).append(text)
    if frames_dropped:
        fails.append(f"{frames_dropped} frames dropped")
    verdict = "not met" if fails else "inconclusive" if unresolved else "met"
    return {
        "ratio_on_off": {"tick_lateness_p99": tick, "missed_per_sent": missed},
        "miss_excess_p_value": p_value,
        "fails": fails,
        "inconclusive": unresolved,
        "verdict": verdict,
        "met": verdict == "met",
    }


def compare(args: argparse.Namespace, tmp: Path, measure: Measure, progress=None) -> dict:
    """``args.pairs`` pairs of runs, Rerun off and on (every frame saved to an .rrd in ``tmp``)."""
    runs: dict[str, list[dict]] = {m: [] for m in MODES}
    round_trips: dict[str, list[list[float]]] = {m: [] for m in MODES}
    load_before, rrd_bytes, sequence = os.getloadavg(), 0, []
    for i in range(args.pairs):
        for mode in pair_order(i):
            sequence.append(mode)
            folder = tmp / f"{mode}-{i + 1}"
            folder.mkdir()
            rrd = folder / "loop.rrd"
            result, rt = measure(args, folder, rerun_server_args(rrd) if mode == "on" else [])
            rrd_bytes += rrd.stat().st_size if rrd.exists() else 0
            runs[mode].append(result)
            round_trips[mode].append(rt)
            if progress is not None:
                progress(
                    f"pair {i + 1}/{args.pairs}, Rerun {mode}: tick lateness p99 "
                    f"{result['tick_lateness_us']['p99']:.1f} us, missed "
                    f"{result['targets']['missed']}, dropped "
                    f"{result['viewer'].get('frames_dropped', 0)}"
                )
    off, on = pool(runs["off"], round_trips["off"]), pool(runs["on"], round_trips["on"])
    frames = viewer_counts(on)  # the pooled "on" side holds the summed viewer counts
    return {
        "off": off,
        "on": on,
        "pairs": args.pairs,
        "sequence": sequence,
        "server_args": list(args.server_arg),
        "runs": [{"off": a, "on": b} for a, b in zip(runs["off"], runs["on"], strict=False)],
        **frames,
        # a frame per streamed answer, EXPIRED ones included (docs/viewer.md)
        "frames_answered": on["server"]["counters"]["answered"],
        "rrd_bytes": rrd_bytes,
        "viewer_error": on["viewer"].get("error"),
        **judge(off, on, frames["frames_dropped"]),
        "machine": {
            "cpus": os.cpu_count(),
            "loadavg_before": list(load_before),
            "loadavg_after": list(os.getloadavg()),
        },
    }


def report(c: dict) -> str:
    """The comparison as text: the pooled figures side by side, each pair, the verdict."""
    off, on, m = c["off"], c["on"], c["machine"]
    lines = [
        f"pdq-bench loop --compare-rerun: {off['robot']} at {off['rate_hz']:g} Hz, "
        f"{c['pairs']} pair(s) of {c['runs'][0]['off']['seconds']:g} s runs in alternating "
        f"order, Rerun off / on (every frame saved to an .rrd); pooled figures (load avg "
        f"before {m['loadavg_before'][0]:.2f}, after {m['loadavg_after'][0]:.2f}, "
        f"{m['cpus']} CPUs)",
        *side_by_side(off, on, ("off", "on")),
    ]
    for key, label in (
        ("ticks_later_than_us", "ticks later than"),
        ("serving_ticks_later_than_us", "  of them while serving"),
    ):
        cells = ", ".join(f">{t} us {off[key][t]}/{on[key][t]}" for t in off[key])
        lines.append(f"  {label} (off/on): {cells}")
    for i, run in enumerate(c["runs"], 1):
        a, b = run["off"], run["on"]
        lines.append(
            f"  pair {i}: tick lateness p99 {a['tick_lateness_us']['p99']:.1f} / "
            f"{b['tick_lateness_us']['p99']:.1f} us, missed {a['targets']['missed']} / "
            f"{b['targets']['missed']}, frames dropped {b['viewer'].get('frames_dropped', 0)}"
        )
    error = f"; viewer error: {c['viewer_error']}" if c["viewer_error"] else ""
    lines.append(
        f"  viewer (on): {c['frames_recorded']} frames recorded of {c['frames_answered']} "
        f"answered (priming included), {c['frames_dropped']} dropped, .rrd "
        f"{c['rrd_bytes'] / 1e6:.1f} MB{error}"
    )
    r = c["ratio_on_off"]
    lines.append(
        f"  on/off: tick lateness p99 x{cell(r['tick_lateness_p99'], '{:.2f}')}, misses "
        f"per target sent x{cell(r['missed_per_sent'], '{:.2f}')} (binomial p-value of "
        f"an excess over +{100 * (RERUN_TOLERANCE - 1):.0f} %: "
        f"{c['miss_excess_p_value']:.3f})"
    )
    target = (
        f"target (Rerun on within {100 * (RERUN_TOLERANCE - 1):.0f} % of off for tick "
        "lateness p99 and misses, no frame dropped)"
    )
    detail = {
        "met": "",
        "not met": ": " + "; ".join(c["fails"]),
        "inconclusive": ": " + "; ".join(c["inconclusive"]) + " is within counting noise; run more pairs",
    }[c["verdict"]]
    lines.append(f"  {target}: {c['verdict']}{detail}")
    return "\n".join(lines)


def plot_lateness(c: dict, path: Path) -> Path:
    """A PNG of the share of ticks later than x, Rerun off against on, pooled over the pairs
    (log-log): the whole distribution, where the p99 is one point of it.

    Raises:
        PlotError: matplotlib is missing.
    """
    from pdqik.bench.paper.plots import pyplot

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.5))
    for mode, colour in (("off", "tab:blue"), ("on", "tab:red")):
        hists = [
            r[mode]["histograms"]["tick_lateness"]
            for r in c["runs"]
            if "tick_lateness" in r[mode].get("histograms", {})
        ]
        x, share = histogram_exceedance(hists)
        ax.step(
            x,
            share,
            where="pre",
            color=colour,
            label=f"Rerun {mode}: p99 {c[mode]['tick_lateness_us']['p99']:.1f} us",
        )
    ax.axhline(0.01, color="grey", lw=0.8, ls="--", label="1 % of ticks (p99)")
    ax.set_xlim(left=0.1)  # below that every tick is "late" by the clock read itself
    ax.set(
        xscale="log",
        yscale="log",
        xlabel="tick lateness x, us",
        ylabel="share of ticks at least x late",
        title=f"pdq-bench loop --compare-rerun: {c['pairs']} pair(s), {c['off']['rate_hz']:g} Hz",
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def print_progress(text: str) -> None:
    """Progress lines of a long comparison, as log lines."""
    logging.getLogger("pdqik.bench").info("%s", text)
