"""What `pdq-bench loop` prints (pdqik.bench.loop_report)."""

from __future__ import annotations

import pytest

from pdqik.bench.figures import percentiles
from pdqik.bench.loop_report import echo_report, report


def _run(**changes: object) -> dict:
    """A run's figures as `pdq-bench loop` measures them (the keys the report reads)."""
    figures = percentiles([100.0, 200.0, 300.0])
    run: dict = {
        "seconds": 2.0,
        "rate_hz": 1000.0,
        "robot": "paper3",
        "tick_lateness_us": figures,
        "receive_to_publish_us": figures,
        "round_trip_us": figures,
        "solve_time_us": figures,
        "targets": {"sent": 2000, "answered": 1990, "superseded": 6, "rejected": 0, "lost": 4, "missed": 3},
        "server": {
            "counters": {
                "received": 2005,
                "answered": 1995,
                "superseded": 6,
                "rejected": 0,
                "missed_gc": 0,
                "missed_solver": 2,
                "missed_scheduling": 1,
            },
            "ticks": 2500,
            "ticks_skipped": 1,
            "phase_shifts": 0,
            "gc": {"collections_in_loop": 0, "in_loop_ms": 0.0},
            "exit_code": 0,
            "stop_s": 0.25,
        },
        "idle_latency": {},
        "link": None,
        "machine": {"cpus": 2, "loadavg_before": [0.5, 0.4, 0.3], "loadavg_after": [0.7, 0.5, 0.3]},
    }
    run.update(changes)
    return run


def test_a_run_reports_its_header_latency_rows_and_accounting():
    lines = report(_run()).splitlines()
    assert lines[0].startswith("pdq-bench loop: paper3 at 1000 Hz for 2 s (load avg before 0.50, after 0.70")
    assert lines[0].endswith("2 CPUs; idle latency not requested)")
    tick = "  tick lateness          p50    200.0  p99    298.0  p99.9    299.8  max     300.0  (n=3)"
    assert lines[2] == tick
    assert "missed 3 (0.150 %)" in lines[6]
    assert "solver 2, scheduling 1; ticks 2500, skipped 1" in lines[8]
    assert len(lines) == 9  # no link, no late-tick figures


def test_a_figure_without_samples_says_so():
    text = report(_run(round_trip_us=percentiles([])))
    assert "  round trip (client)    no samples" in text.splitlines()


@pytest.mark.parametrize(
    ("idle", "said"),
    [
        ({"requested_us": None}, "idle latency not requested"),
        ({"requested_us": 0, "granted": True}, "idle CPUs held to 0 us"),
        ({"requested_us": 20, "granted": False}, "idle latency 20 us refused"),
    ],
)
def test_the_header_says_what_became_of_the_idle_latency_request(idle, said):
    assert report(_run(idle_latency=idle)).splitlines()[0].endswith(f"; {said})")


def test_a_link_is_reported_with_the_directions_it_measured():
    measured = {"mean": 5.0, "std": 1.0, "p99": 7.5, "max": 8.25}
    link = {
        "delay_ms": 5.0,
        "jitter_ms": 1.0,
        "cuts": 0,
        "up": {"delay_ms": measured},
        "down": {"delay_ms": {"mean": None}},
    }
    lines = report(_run(link=link)).splitlines()
    assert "  link: 5 ms ± 1 ms one way, 0 cuts" in lines
    assert "    up: one-way delay mean 5.00 ms, std 1.00 ms, p99 7.50 ms, max 8.25 ms" in lines
    assert not any(line.startswith("    down:") for line in lines)


def test_late_ticks_are_reported_by_threshold_and_by_what_came_before():
    late = {"threshold_us": 100.0, "after_answer": 4, "after_empty_poll": 3, "after_wait": 2, "after_tick": 1}
    run = _run(
        ticks_later_than_us={"100": 10, "500": 1},
        late_ticks=late,
        tick_lateness_serving_us={"p99": 42.0, "count": 1500},
    )
    lines = report(run).splitlines()
    assert lines[-2] == "  ticks later than: 100 us 10, 500 us 1; while serving p99 42.0 us (n=1500)"
    assert lines[-1].startswith("  ticks later than 100 us, after: an answer 4, an empty poll")
    assert lines[-1].endswith("3, a wait 2, a tick 1")


def test_the_echo_comparison_says_what_the_server_adds_to_the_round_trip():
    comparison = {
        "echo": _run(),
        "server": _run(),
        "round_trip_added_by_server_us": {"p50": 12.25, "p99": 40.0},
        "machine": {"cpus": 2, "loadavg_before": [0.5], "loadavg_after": [0.75]},
    }
    lines = echo_report(comparison).splitlines()
    assert lines[0].startswith("pdq-bench loop --compare-echo: paper3 at 1000 Hz, 2 s each")
    assert "(load avg before 0.50, after 0.75, 2 CPUs)" in lines[0]
    assert lines[-1].startswith("  the server adds 12.2 us to the round trip at p50 and 40.0 us at p99")
    assert any(line.split()[:3] == ["round", "trip", "p50"] for line in lines[1:-1])
