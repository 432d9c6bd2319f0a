"""pdq-loadtest: a small run whose accounting closes."""

from __future__ import annotations

import json

from pdqik.client.loadtest_cli import main as loadtest_main


def test_a_small_load_test_closes_its_accounting_per_client_and_in_total(tmp_path, capsys):
    out = tmp_path / "load.json"
    code = loadtest_main(["--clients", "2", "--robots", "2", "--rate", "200", "--seconds", "1",
                          "--json", str(out)])
    assert code == 0
    report = json.loads(out.read_text())
    t = report["targets"]
    assert t["sent"] == t["answered"] + t["superseded"] + t["lost"]
    assert 300 <= t["sent"] <= 402  # 2 clients x 200 Hz x 1 s, paced
    for c in report["clients"]:
        ct = c["targets"]
        assert ct["sent"] == ct["answered"] + ct["superseded"] + ct["lost"]
    assert set(report["round_trip_us"]) == {"p50", "p99", "p999", "max"}
    assert set(report["servers"]) == {"lt0", "lt1"}
    assert "closes" in capsys.readouterr().out


def test_bad_arguments_are_refused_with_the_reason(capsys):
    assert loadtest_main(["--clients", "99"]) == 2
    assert "--clients 99 is outside 1..16" in capsys.readouterr().err
    assert loadtest_main(["--connect", "tcp/10.0.0.1:7447", "--robot-ids", "x"]) == 2
    assert "only loopback endpoints" in capsys.readouterr().err
