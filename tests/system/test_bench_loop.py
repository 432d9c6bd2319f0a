"""`pdq-bench loop` runs end to end (briefly) and writes the JSON the issue asks for."""

from __future__ import annotations

import math

import pytest

from bench_process import bench_loop_json
from pm_qos import device_writable

pytestmark = pytest.mark.system


def test_a_short_loop_benchmark_writes_every_figure_and_accounts_for_every_target(tmp_path):
    done, result = bench_loop_json(tmp_path / "loop.json", "--seconds", "1", "--rate", "200", timeout_s=180)
    assert "round trip (client)" in done.stdout and "misses by cause" in done.stdout
    for key in ("tick_lateness_us", "receive_to_publish_us", "round_trip_us"):
        assert set(result[key]) >= {"p50", "p99", "p999", "max"}, key
        assert result[key]["count"] > 0 and result[key]["p50"] <= result[key]["max"]
    t = result["targets"]
    assert set(t) >= {"sent", "answered", "superseded", "lost", "missed"}
    assert t["sent"] == 200  # the client puts with congestion control BLOCK: every one goes out
    assert t["answered"] + t["superseded"] + t["rejected"] + t["lost"] == t["sent"]
    # the server's answers go out under DROP: how many a loaded machine loses is a figure
    assert t["answered"] > 0 and t["rejected"] == 0
    assert result["server"]["exit_code"] == 0
    assert result["idle_latency"]["requested_us"] == 0  # the server's default PM QoS request
    assert result["idle_latency"]["granted"] == device_writable()


def _finite_figures(
    result: dict, keys=("tick_lateness_us", "receive_to_publish_us", "round_trip_us")
) -> None:
    for key in keys:
        p = result[key]
        assert all(math.isfinite(p[q]) for q in ("p50", "p99", "p999", "max")), (key, p)
    assert all(isinstance(v, int) for v in result["targets"].values())


def test_compare_rerun_runs_off_then_on_and_counts_the_recorded_frames(tmp_path):
    done, result = bench_loop_json(
        tmp_path / "compare.json", "--compare-rerun", "--seconds", "2", "--rate", "200", timeout_s=300
    )
    assert "--compare-rerun" in done.stdout and "on/off" in done.stdout
    assert set(result) >= {"off", "on", "frames_recorded", "frames_dropped"}
    for run in ("off", "on"):
        _finite_figures(result[run])
        assert result[run]["targets"]["sent"] == 400 and result[run]["server"]["exit_code"] == 0
    assert result["off"]["viewer"]["mode"] == "off" and result["on"]["viewer"]["mode"] == "save"
    assert isinstance(result["frames_recorded"], int) and isinstance(result["frames_dropped"], int)
    assert result["frames_recorded"] > 0
    assert result["frames_recorded"] + result["frames_dropped"] == result["frames_answered"]


def test_compare_echo_measures_the_same_client_against_the_echo_then_the_server(tmp_path):
    done, result = bench_loop_json(
        tmp_path / "echo.json", "--compare-echo", "--seconds", "1", "--rate", "200", timeout_s=300
    )
    assert "--compare-echo" in done.stdout and "server/echo" in done.stdout
    _finite_figures(result["server"])
    _finite_figures(result["echo"], ("receive_to_publish_us", "round_trip_us"))
    # the echo has no ticks: its tick lateness is "no data", not a 0 us lateness
    assert result["echo"]["tick_lateness_us"] == {
        "p50": None,
        "p99": None,
        "p999": None,
        "max": None,
        "count": 0,
    }
    for run in ("echo", "server"):
        t = result[run]["targets"]
        assert t["sent"] == 200 and t["answered"] + t["superseded"] + t["lost"] == 200 and t["answered"] > 0
        assert result[run]["server"]["exit_code"] == 0
    assert result["echo"]["solve_time_us"]["count"] == 0  # the echo solves nothing
    assert result["echo"]["receive_to_publish_us"]["count"] >= 200
    added = result["round_trip_added_by_server_us"]
    assert added["p50"] == result["server"]["round_trip_us"]["p50"] - result["echo"]["round_trip_us"]["p50"]


def test_over_a_delaying_link_the_round_trip_takes_both_delays_and_the_link_is_reported(tmp_path):
    done, result = bench_loop_json(
        tmp_path / "link.json",
        "--seconds",
        "1",
        "--rate",
        "200",
        "--link-delay-ms",
        "5",
        "--link-jitter-ms",
        "1",
        "--link-seed",
        "3",
        timeout_s=180,
    )
    assert "link: 5 ms ± 1 ms one way" in done.stdout
    link = result["link"]
    assert link["delay_ms"] == 5.0 and link["jitter_ms"] == 1.0 and link["accepted"] >= 1
    assert link["up"]["delay_ms"]["p50"] >= 4.0 and link["down"]["delay_ms"]["p50"] >= 4.0
    assert result["round_trip_us"]["p50"] >= 2 * 4000.0  # never early: 2 x (D - J)
    t = result["targets"]
    assert t["answered"] + t["superseded"] + t["rejected"] + t["lost"] == t["sent"] == 200


def test_link_flags_without_the_delay_are_a_usage_error(tmp_path):
    from bench_process import run_bench_loop

    done = run_bench_loop("--link-jitter-ms", "2", timeout_s=60)
    assert done.returncode == 2 and "--link-jitter-ms, --link-seed and --link-cut-every-s need" in done.stderr
