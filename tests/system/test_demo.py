"""pdq-demo (the README's ./docs/demo): server and simulated haptic client end to end, its files
written under the current directory's out/, never into the installed package."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from pdqik.client.haptic import demo

from rrd_reading import Recording

pytestmark = pytest.mark.system

DEMO_TIMEOUT_S = 180.0  # a cold solver cache compiles first


def _state(path: Path) -> tuple[bool, float]:
    return (path.exists(), path.stat().st_mtime if path.exists() else 0.0)


def test_a_short_demo_records_and_writes_its_stats_under_the_current_directory(tmp_path):
    package_out = Path(demo.__file__).resolve().parents[2] / "out"
    before = [_state(package_out / name) for name in ("demo-server-stats.json", "demo.rrd")]
    done = subprocess.run(
        [sys.executable, "-m", "pdqik.client.haptic.demo", "--seconds", "0.5"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=DEMO_TIMEOUT_S,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    stats = json.loads((tmp_path / "out" / "demo-server-stats.json").read_text())
    assert stats["viewer"]["frames_recorded"] > 0
    assert Recording(tmp_path / "out" / "demo.rrd").entity_paths  # a recording, read back
    viewer = Path(sys.executable).with_name("rerun")
    assert f"recording: out/demo.rrd  (open it with: {viewer} out/demo.rrd)" in done.stdout
    after = [_state(package_out / name) for name in ("demo-server-stats.json", "demo.rrd")]
    assert after == before  # nothing written beside the installed package
