"""`pdq-bench link`, shortened: pdq-haptic through a delaying link; the instrument's figures (the
link measured no shorter than it was asked, every figure of issue 26's table present). What the
figures are on today's server is the benchmark's to print, not this test's to judge."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.system


def test_a_short_link_run_reports_the_link_and_every_figure_of_the_issue(tmp_path):
    out = tmp_path / "link.json"
    cmd = [sys.executable, "-m", "pdqik.bench.cli", "link", "--delay-ms", "5", "--jitter-ms", "1"]
    cmd += ["--seed", "1", "--seconds", "2", "--json", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=240, check=False)
    assert done.returncode in (0, 1), done.stdout + done.stderr  # 1: issue 26's targets not met
    assert "pdq-bench link: 5 ms ± 1 ms one way" in done.stdout and "issue 26 targets" in done.stdout
    fig = json.loads(out.read_text())
    for direction in ("up", "down"):
        delay = fig["link"][direction]["delay_ms"]
        assert delay["p50"] >= 4.0 and delay["mean"] >= 4.0, delay  # never early: D - J
    assert set(fig["targets_met"]) == {"approach_settled", "expired_share", "stale_share"}
    if fig["haptic"] is None:  # the approach failed: its message is the figure
        assert fig["failure"] and "approach" in fig["failure"], done.stdout
        return
    h = fig["haptic"]
    assert h["round_trip_us"]["p50"] >= 2 * 4000.0  # both delays
    assert h["answered"] > 0 and h["ticks"] > 0
    assert fig["tracking_error_mm"]["count"] > 0 and fig["tracking_error_mm"]["p50"] >= 0.0
