"""pdq-bench callgrind against the real server parts under valgrind: every phase counted, every
measured answer OK (the figures themselves are measured, not asserted)."""

from __future__ import annotations

import json
import shutil

import pytest

from pdqik.bench.cli import main

pytestmark = [
    pytest.mark.system,
    pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed"),
]


def test_callgrind_counts_every_phase_of_a_short_stream(tmp_path, capsys):
    out = tmp_path / "callgrind.json"
    args = ["callgrind", "--rounds", "10", "--warmup-rounds", "60", "--ticks", "10", "--json", str(out)]
    assert main(args) == 0
    record = json.loads(out.read_text())
    assert record["statuses"] == {"OK": 20}
    phases = {p["name"]: p for p in record["phases"]}
    assert set(phases) == {"rounds_with_ticks", "rounds", "ticks"}
    for p in phases.values():
        assert 0 < p["loop_instructions"] <= p["instructions"]
        assert p["per_unit"] == pytest.approx(p["instructions"] / p["units"])
    assert "instr/unit" in capsys.readouterr().out
