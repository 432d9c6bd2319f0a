"""`pdq-bench fuzz`, shortened: seeded Target payloads and key expressions against a real server,
the counters reconciled."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.system


def test_a_seeded_fuzz_of_payloads_and_keys_reconciles_every_counter(tmp_path):
    out = tmp_path / "fuzz.json"
    cmd = [sys.executable, "-m", "pdqik.bench.cli", "fuzz", "--payloads", "1500", "--keys", "150"]
    done = subprocess.run(
        [*cmd, "--seed", "7", "--json", str(out)], capture_output=True, text=True, timeout=240, check=False
    )
    fig = json.loads(out.read_text())
    assert done.returncode == 0, done.stdout + done.stderr + json.dumps(fig["checks"])
    assert fig["reconciled"] and fig["server"]["rejected"] > 100 and fig["server"]["answered"] > 100
    assert fig["sent"]["key_puts"] > 0 and fig["sent"]["queries"] > 0
