"""pdq-loadtest: a small run whose accounting closes."""

from __future__ import annotations

import json

import pytest

from pdqik.client.loadtest.cli import main as loadtest_main

pytestmark = pytest.mark.system


def test_a_small_load_test_closes_its_accounting_per_client_and_in_total(tmp_path, capsys):
    out = tmp_path / "load.json"
    code = loadtest_main(
        ["--clients", "2", "--robots", "2", "--rate", "200", "--seconds", "1", "--json", str(out)]
    )
    assert code == 0
    report = json.loads(out.read_text())
    t = report["targets"]
    assert t["sent"] == t["answered"] + t["superseded"] + t["lost"]
    for c in report["clients"]:
        ct = c["targets"]
        assert ct["sent"] == ct["answered"] + ct["superseded"] + ct["lost"]
        # 200 Hz x 1 s, paced: one target per deadline taken, the deadlines a late client passed
        # over counted as skipped (a loaded machine skips more, never sends more)
        assert 0 < ct["sent"] <= 200 and ct["sent"] + c["skipped_ticks"] >= 200, c
    assert set(report["round_trip_us"]) == {"p50", "p99", "p999", "max"}
    assert set(report["servers"]) == {"lt0", "lt1"}
    assert "closes" in capsys.readouterr().out


def test_the_clients_late_answers_and_the_servers_missed_count_the_same_statuses(tmp_path, capsys):
    out = tmp_path / "late.json"
    # a 20 us budget: most answers are late (DEADLINE_MISSED); the clients' "miss" and "exp"
    # count the statuses of the server's "missed" and "expired"
    argv = ["--rate", "200", "--seconds", "1", "--server-arg=--deadline-us=20", "--json", str(out)]
    assert loadtest_main(argv) == 0
    report = json.loads(out.read_text())
    t, server = report["targets"], report["servers"]["lt0"]
    assert t["missed"] > 0.5 * t["answered"]
    # every late answer a client received was counted by the server; the server's count is
    # larger only by late answers that never reached the client (lost)
    assert t["missed"] <= server["missed"] <= t["missed"] + t["lost"], (t, server)
    assert t["expired"] <= server["expired"] <= t["expired"] + t["lost"], (t, server)
    text = capsys.readouterr().out
    assert (
        f"DEADLINE_MISSED: the clients received {t['missed']}, the server counted {server['missed']}" in text
    )


def test_the_late_answers_line_says_what_the_server_counted_beyond_the_clients():
    from pdqik.client.loadtest.cli import late_answers_line

    step = {
        "targets": {"missed": 53, "expired": 2},
        "servers": {"lt0": {"missed": 100, "expired": 2}, "lt1": {"missed": 27, "expired": 0}},
    }
    assert late_answers_line(step) == (
        "  late answers: DEADLINE_MISSED: the clients received 53, the server counted 127; 74 did not "
        "reach these clients (lost, or another client's); EXPIRED: the clients received 2, the server "
        "counted 2; 0 did not reach these clients (lost, or another client's)"
    )


def _usage_error(argv: list[str], capsys) -> str:
    with pytest.raises(SystemExit) as info:
        loadtest_main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: pdq-loadtest")
    return err


def test_bad_arguments_are_refused_with_the_usage_and_the_reason(capsys):
    assert "--clients 99 is outside 1..16" in _usage_error(["--clients", "99"], capsys)
    assert "only loopback endpoints" in _usage_error(
        ["--connect", "tcp/10.0.0.1:7447", "--robot-ids", "x"], capsys
    )


def _step(
    sent: int,
    superseded: int = 0,
    missed: int = 0,
    lost: int = 0,
    rate_hz: float = 1000.0,
    seconds: float = 1.0,
) -> dict:
    return {
        "rate_hz": rate_hz,
        "seconds": seconds,
        "targets": {
            "sent": sent,
            "answered": sent - superseded - lost,
            "superseded": superseded,
            "lost": lost,
            "missed": missed,
        },
    }


def test_a_step_is_sustainable_only_with_few_misses_few_superseded_and_the_rate_reached(capsys):
    from pdqik.client.loadtest.cli import build_parser, judge_step

    args = build_parser().parse_args(["--ramp"])
    cases = [
        (_step(1000), True),
        (_step(1000, missed=2), False),
        (_step(1000, lost=2), False),
        (_step(1000, superseded=20), False),
        (_step(850), False),
        (_step(1000, superseded=9), True),
    ]
    for step, want in cases:
        judge_step(step, args)
        assert step["sustainable"] is want, step
    assert "not sustainable" in capsys.readouterr().out


def test_a_ramp_reports_every_steps_verdict_and_the_highest_sustainable_rate(tmp_path):
    out = tmp_path / "ramp.json"
    code = loadtest_main(
        [
            "--ramp",
            "--rate",
            "200",
            "--ramp-factor",
            "2",
            "--ramp-steps",
            "2",
            "--seconds",
            "1",
            "--json",
            str(out),
        ]
    )
    assert code == 0
    report = json.loads(out.read_text())
    steps = report["steps"]
    assert 1 <= len(steps) <= 2 and steps[0]["rate_hz"] == 200
    for s in steps:
        assert {"sustainable", "achieved_hz", "superseded_fraction", "miss_fraction"} <= set(s)
    if steps[0]["sustainable"]:
        assert len(steps) == 2 and steps[1]["rate_hz"] == 400
    ok = [s["rate_hz"] for s in steps if s["sustainable"]]
    assert report["sustainable_rate_hz"] == (max(ok) if ok else None)


def test_a_load_test_over_a_delaying_link_reports_the_link_and_its_round_trips_take_both_delays(tmp_path):
    out = tmp_path / "load-link.json"
    argv = ["--rate", "200", "--seconds", "1", "--link-delay-ms", "5", "--link-jitter-ms", "1"]
    assert loadtest_main([*argv, "--json", str(out)]) == 0
    report = json.loads(out.read_text())
    link = report["link"]
    assert link["delay_ms"] == 5.0 and link["accepted"] >= 1 and link["up"]["chunks"] > 0
    assert report["round_trip_us"]["p50"] >= 2 * 4000.0  # never early: 2 x (D - J)
    t = report["targets"]
    assert t["sent"] == t["answered"] + t["superseded"] + t["lost"] > 0


def test_link_flags_out_of_range_are_a_usage_error(capsys):
    assert "need finite values with 0 <= jitter <= delay" in _usage_error(
        ["--link-delay-ms", "1", "--link-jitter-ms", "3"], capsys
    )
