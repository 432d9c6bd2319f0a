"""pdq-bench soak, short (6 s): the real server and client processes at 1 kHz; the accounting
reconciles and every figure is there and plausible."""

from __future__ import annotations

import argparse
import time

import pytest

from pdqik.bench.errors import BenchError
from pdqik.bench.soak import DEFAULT_ROBOT, run_soak

pytestmark = pytest.mark.system


def test_a_short_soak_reconciles_and_reports_the_resources_of_both_processes(capsys):
    t0 = time.monotonic()
    fig = run_soak(argparse.Namespace(minutes=0.1, warmup_s=2.0, robot=DEFAULT_ROBOT, json=None))
    wall_s = time.monotonic() - t0
    c = fig["client"]
    print({k: c[k] for k in ("sent", "answered", "superseded", "rejected", "lost", "missed")})
    assert fig["accounting_closes"]
    assert c["sent"] == c["answered"] + c["superseded"] + c["rejected"] + c["lost"]
    # paced at 1 kHz (the approach too): never more than one target per ms of the whole run;
    # how many fewer, and how many are answered rather than superseded, is the machine's speed
    assert 0 < c["sent"] <= 1000.0 * wall_s and c["answered"] > 0, (c, wall_s)
    assert 0 <= c["missed"] <= c["answered"]
    assert fig["server_counters"]["received"] >= c["answered"]
    for moment in ("start", "after_warmup", "end"):
        for who in ("server", "client"):
            r = fig["resources"][moment][who]
            assert 10.0 < r["rss_mb"] < 2000.0 and 3 <= r["fds"] < 1000 and 1 <= r["threads"] < 200, r
    assert abs(fig["growth_after_warmup"]["server"]["rss_mb"]) < 50.0
    targets = {"lost", "missed_fraction", "server_rss_growth_mb", "threads_and_fds_not_grown"}
    assert set(fig["targets_met"]) == targets


def test_a_soak_of_no_length_or_a_warm_up_beyond_it_is_refused():
    with pytest.raises(BenchError, match=r"--minutes 0: allowed 0 < N"):
        run_soak(argparse.Namespace(minutes=0.0, warmup_s=None, robot=DEFAULT_ROBOT, json=None))
    with pytest.raises(BenchError, match=r"--warmup-s 60: allowed 0 <= S < the run \(6 s\)"):
        run_soak(argparse.Namespace(minutes=0.1, warmup_s=60.0, robot=DEFAULT_ROBOT, json=None))
