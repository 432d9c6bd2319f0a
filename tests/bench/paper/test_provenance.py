"""Where a run came from: machine, CPU, commit, load (pdqik.bench.paper.provenance)."""

from __future__ import annotations

import math
import re

from pdqik.bench.paper import provenance


def test_machine_info_names_the_commit_cpu_versions_date_and_load():
    info = provenance.machine_info(0.5)
    for key in ("platform", "python", "processor", "cpus", "git", "git_commit", "numpy", "date_utc"):
        assert info[key] not in ("", None), key
    # this test runs in a git checkout: a full 40-digit commit
    assert re.fullmatch(r"[0-9a-f]{40}", info["git_commit"])
    assert re.fullmatch(r"\d{4}-\d\d-\d\d \d\d:\d\d UTC", info["date_utc"])
    assert info["load_average_start"] == 0.5
    assert math.isnan(info["load_average_end"]) or info["load_average_end"] >= 0.0


def test_cpu_model_is_a_name_not_an_empty_string():
    assert provenance.cpu_model().strip()
