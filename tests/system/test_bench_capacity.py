"""pdq-bench capacity end to end, both layouts: the accounting closes, the server's counters agree,
every figure is there and consistent with the others (no speed is asserted)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.system

RATE_HZ = 200.0
SECONDS = 1.0


def test_both_layouts_are_measured_with_every_figure_present_and_consistent(tmp_path):
    out = tmp_path / "capacity.json"
    done = subprocess.run(
        [
            sys.executable, "-m", "pdqik.bench.cli", "capacity", "--layout", "both", "--robots", "1,2",
            "--rate", f"{RATE_HZ:g}", "--seconds", f"{SECONDS:g}", "--keep-going", "--phases", "2",
            "--server-arg=--busy-hold-s=0", "--json", str(out),
        ],
        capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    figures = json.loads(out.read_text())
    steps = figures["steps"]
    assert [(s["layout"], s["robots"]) for s in steps] == [
        ("single", 1), ("workers", 1), ("single", 2), ("workers", 2)
    ]  # fmt: skip
    for step in steps:
        _check_step(step)
    assert set(figures["largest_holding"]) == {"single", "workers"}
    for layout, largest in figures["largest_holding"].items():
        held = [s["robots"] for s in steps if s["layout"] == layout and s["holds"]]
        assert largest == (max(held) if held else None)
    assert "largest N that holds, single:" in done.stdout and "workers x 2:" in done.stdout


def _check_step(step: dict) -> None:
    t = step["targets"]
    planned = round(RATE_HZ * SECONDS) * step["robots"]
    assert t["sent"] + t["skipped"] == planned
    assert t["sent"] == t["answered"] + t["superseded"] + t["rejected"] + t["lost"]
    assert sum(step["statuses"].values()) == t["answered"]
    assert step["closes"] and step["consistent"] and t["rejected"] == 0
    assert len(step["per_robot"]) == step["robots"]
    assert sum(r["sent"] for r in step["per_robot"]) == t["sent"]
    assert all(a["agrees"] for a in step["server_agreement"].values())
    assert step["round_trip_us"]["count"] == t["answered"] and step["round_trip_us"]["p50"] > 0
    assert step["miss_fraction"] == pytest.approx((t["missed"] + t["lost"]) / t["sent"])
    server, generator = step["server"], step["generator"]
    assert server["answered"] >= t["answered"]
    assert server["cpu_s_total"] > 0 and server["cpu_us_per_answer"] == pytest.approx(
        1e6 * server["cpu_s_total"] / server["answered"]
    )
    roles = set(server["cpu_s"])
    if step["layout"] == "single":
        assert roles == {"server"}
    else:
        assert {"supervisor", "router"} <= roles and sum(r.startswith("worker (") for r in roles) == step[
            "robots"
        ]
    assert server["receive_to_publish_us"]["count"] >= t["answered"]
    assert generator["targets"] == t["sent"] and 0 < generator["answers"] <= t["answered"]
    assert generator["sender_us_per_target"] > 0 and generator["process_cpu_s"] >= generator["sender_cpu_s"]
    assert generator["cpu_share_cores"] > 0 and generator["fifo"] == "off"
    machine = step["machine"]
    assert machine["cpus"] >= 1 and machine["busy_cores"] > 0 and len(machine["loadavg_before"]) == 3
    assert step["deployment_exit_code"] == 0
    assert step["holds"] == (not step["why_not"])
