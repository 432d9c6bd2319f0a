"""The Rerun on/off comparison: pair order, pooling, the misses' test and the verdict."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pdqik.bench.rerun import judge, miss_excess_p_value, pair_order, plot_lateness, pool
from pdqik.server.runtime.telemetry import LatencyWindow

from bench_process import bench_loop_json, run_bench_loop

pytestmark = pytest.mark.system


def test_pairs_alternate_their_order_so_that_drift_weighs_on_both_sides():
    assert [pair_order(i) for i in range(4)] == [("off", "on"), ("on", "off"), ("off", "on"), ("on", "off")]


def test_the_miss_test_is_the_binomial_tail_at_ten_percent_more_misses():
    assert miss_excess_p_value(0, 1000, 0, 1000) == 1.0
    # 5 misses, all with Rerun on, equal targets: P = p^5 with p = 1.1 / 2.1
    assert miss_excess_p_value(5, 1000, 0, 1000) == pytest.approx((1.1 / 2.1) ** 5)
    assert miss_excess_p_value(0, 1000, 5, 1000) == 1.0
    # one more miss with Rerun on is noise, not a 10 % excess
    assert miss_excess_p_value(2, 1000, 1, 1000) > 0.3
    # thousands of misses: computed in logs, no float overflow; even split = no excess
    assert 0.9 < miss_excess_p_value(1500, 30_000, 1500, 30_000) <= 1.0
    assert miss_excess_p_value(2000, 30_000, 1000, 30_000) < 1e-6


def _run(rng: np.random.Generator, sent: int, missed: int, scale_ns: float) -> tuple[dict, list]:
    windows = {
        k: LatencyWindow(10.0, start_ns=0)
        for k in ("tick_lateness", "tick_lateness_serving", "receive_to_publish", "solve_time")
    }
    for w in windows.values():
        for v in rng.exponential(scale_ns, size=500).astype(np.int64).tolist():
            w.record_ns(v)
    pct = {k: w.total().as_dict() for k, w in windows.items()}
    counts = {"2": 3, "5": 2}
    result = {
        "seconds": 1.0,
        "rate_hz": 1000.0,
        "robot": "r",
        "tick_lateness_us": pct["tick_lateness"],
        "tick_lateness_serving_us": pct["tick_lateness_serving"],
        "receive_to_publish_us": pct["receive_to_publish"],
        "solve_time_us": pct["solve_time"],
        "round_trip_us": {},
        "ticks_later_than_us": counts,
        "serving_ticks_later_than_us": counts,
        "late_ticks": {"threshold_us": 5.0, "after_answer": 1, "after_empty_poll": 1},
        "targets": {"sent": sent, "answered": sent - missed, "missed": missed, "lost": 0},
        "misses_by_cause": {"gc": 0, "solver": 0, "scheduling": missed},
        "server": {
            "counters": {"answered": sent},
            "ticks": 500,
            "ticks_skipped": 0,
            "phase_shifts": 1,
            "gc": {"collections_in_loop": 0, "in_loop_ms": 0.0},
            "realtime": {},
            "exit_code": 0,
            "stop_s": 0.1,
        },
        "viewer": {"mode": "save", "frames_recorded": sent, "frames_dropped": 0, "error": None},
        "idle_latency": {},
        "machine": {"loadavg_before": [0.1], "loadavg_after": [0.2]},
        "histograms": {k: w.total_histogram() for k, w in windows.items()},
    }
    return result, rng.exponential(100.0, size=sent).tolist()


def test_pooling_sums_the_counts_and_takes_percentiles_of_all_samples_together():
    rng = np.random.default_rng(3)
    a, rt_a = _run(rng, 500, 1, 2_000.0)
    b, rt_b = _run(rng, 400, 2, 20_000.0)
    pooled = pool([a, b], [rt_a, rt_b])
    assert pooled["runs"] == 2 and pooled["seconds"] == 2.0
    assert pooled["targets"] == {"sent": 900, "answered": 897, "missed": 3, "lost": 0}
    assert pooled["server"]["ticks"] == 1000 and pooled["server"]["phase_shifts"] == 2
    assert pooled["ticks_later_than_us"] == {"2": 6, "5": 4}
    assert pooled["late_ticks"] == {"threshold_us": 5.0, "after_answer": 2, "after_empty_poll": 2}
    assert pooled["viewer"]["frames_recorded"] == 900
    assert pooled["tick_lateness_us"]["count"] == 1000
    assert pooled["tick_lateness_us"]["max"] == max(
        a["tick_lateness_us"]["max"], b["tick_lateness_us"]["max"]
    )
    assert a["tick_lateness_us"]["p99"] < pooled["tick_lateness_us"]["p99"] <= b["tick_lateness_us"]["p99"]
    assert pooled["round_trip_us"]["count"] == 900
    assert pooled["round_trip_us"]["p50"] == pytest.approx(float(np.percentile(rt_a + rt_b, 50)))
    assert "histograms" not in pooled
    assert pool([a], [rt_a]) is a


def test_the_verdict_names_each_failure():
    rng = np.random.default_rng(5)
    off, _ = _run(rng, 1000, 0, 2_000.0)
    on, _ = _run(rng, 1000, 0, 2_000.0)
    on = {**on, "tick_lateness_us": {**on["tick_lateness_us"], "p99": 1.2 * off["tick_lateness_us"]["p99"]}}
    v = judge(off, on, frames_dropped=0)
    assert not v["met"] and v["fails"] == ["tick lateness p99 x1.20"]
    assert judge(off, off, frames_dropped=0)["met"]
    dropped = judge(off, off, frames_dropped=3)
    assert dropped["fails"] == ["3 frames dropped"]
    many = {**off, "targets": {**off["targets"], "missed": 12}}
    misses = judge(off, many, frames_dropped=0)
    assert misses["fails"][0].startswith("misses 0 -> 12") and misses["miss_excess_p_value"] < 0.05
    one = {**off, "targets": {**off["targets"], "missed": 1}}
    noise = judge(off, one, frames_dropped=0)  # one miss against none: the counts cannot tell
    assert noise["verdict"] == "inconclusive" and not noise["met"] and not noise["fails"]
    assert noise["inconclusive"][0].startswith("misses 0 -> 1")
    assert judge(off, off, frames_dropped=0)["verdict"] == "met"


def test_two_pairs_run_in_alternating_order_and_pool_into_off_and_on(tmp_path):
    done, result = bench_loop_json(
        tmp_path / "pairs.json",
        "--compare-rerun",
        "--pairs",
        "2",
        "--seconds",
        "1",
        "--rate",
        "200",
        timeout_s=420,
    )
    assert "pair 2/2, Rerun off" in done.stderr and "2 pair(s)" in done.stdout
    assert result["sequence"] == ["off", "on", "on", "off"]
    assert len(result["runs"]) == 2 and result["pairs"] == 2
    for side in ("off", "on"):
        runs = [r[side] for r in result["runs"]]
        assert result[side]["targets"]["sent"] == sum(r["targets"]["sent"] for r in runs) == 400
        assert result[side]["tick_lateness_us"]["count"] == sum(r["tick_lateness_us"]["count"] for r in runs)
        assert math.isfinite(result[side]["tick_lateness_us"]["p99"])
    assert result["frames_recorded"] == sum(r["on"]["viewer"]["frames_recorded"] for r in result["runs"])
    assert result["frames_recorded"] + result["frames_dropped"] == result["frames_answered"]
    assert result["verdict"] in ("met", "not met", "inconclusive")
    assert result["met"] == (result["verdict"] == "met") and isinstance(result["fails"], list)
    assert result["server_args"] == []


def test_pairs_and_plot_without_compare_rerun_are_a_usage_error():
    done = run_bench_loop("--pairs", "2", timeout_s=60)
    assert done.returncode == 2 and "belong to --compare-rerun" in done.stderr


def test_the_lateness_plot_is_a_png_of_both_sides(tmp_path):
    rng = np.random.default_rng(9)
    runs = [{"off": _run(rng, 100, 0, 2_000.0)[0], "on": _run(rng, 100, 0, 3_000.0)[0]} for _ in range(2)]
    c = {
        "runs": runs,
        "pairs": 2,
        "off": pool([r["off"] for r in runs], [[1.0], [2.0]]),
        "on": pool([r["on"] for r in runs], [[1.0], [2.0]]),
    }
    png = plot_lateness(c, tmp_path / "plots" / "late.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
