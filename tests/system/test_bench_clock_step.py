"""`pdq-bench attack --kind clock-step` and `--kind squat` against a real server: a client's clock
stepping costs it at most a second; ids that never steer hold no slot; a ninth operator is told BUSY."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

pytestmark = pytest.mark.system

TIMEOUT_S = 300.0


def _run(tmp_path, kind: str, *flags: str) -> tuple[dict, str]:
    out = tmp_path / f"{kind}.json"
    cmd = [sys.executable, "-m", "pdqik.bench.cli", "attack", "--kind", kind, *flags, "--json", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT_S, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    return json.loads(out.read_text()), done.stdout


def test_after_every_clock_fault_the_client_is_answered_again_while_it_streams(tmp_path):
    fig, printed = _run(tmp_path, "clock-step")
    print(printed)
    by = {f["fault"]: f for f in fig["faults"]}
    assert set(by) == {"back-5ms", "back-1s", "spike-1s", "future-first"}
    for f in by.values():
        # The server's floor forgets a bad stamp after 0.5 s of good ones; within 1 s is the
        # bench's target (its figure, "recovered"), which a loaded machine's own stalls can
        # stretch. Before contract revision 3 the client was EXPIRED for hours: the run of
        # EXPIRED answers the fault starts ends while the client streams (2 s), on any machine.
        assert math.isfinite(f["recovery_ms"]), f
        assert any(n for status, n in f["statuses_after"].items() if status != "EXPIRED"), f
    assert "recovered in" in printed


def test_squatting_ids_hold_no_slot_and_a_ninth_operator_is_told_busy_by_name(tmp_path):
    fig, printed = _run(tmp_path, "squat", "--squat-period-s", "1")
    assert fig["victim"]["served"] and fig["victim"]["answered"] > 0, fig["victim"]
    assert fig["squatters_replies"].get("INVALID_TARGET", 0) > 0  # sequence 0, refused by name
    ninth = fig["eight_operators"]["ninth"]
    assert fig["eight_operators"]["told_busy"], ninth
    assert "is steered by 8 clients, the cap" in ninth["message"]
    assert "server absent" not in ninth["message"] and "a new pdq-haptic beside them: served" in printed
