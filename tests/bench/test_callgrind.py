"""pdq-bench callgrind: reading callgrind's files per phase and thread, the robots it serves."""

from __future__ import annotations

from pathlib import Path

import pytest

from pdqik.bench.callgrind import _read_phases
from pdqik.bench.callgrind_server import robots_of
from pdqik.bench.errors import BenchError


def _dump(folder: Path, number: int, thread: int, name: str, instructions: int) -> None:
    text = f"version: 1\ncreator: callgrind-3.19.0\ndesc: Trigger: dump {name}\nsummary: {instructions}\n"
    (folder / f"callgrind.out.{number}-{thread:02d}").write_text(text + "fn=x\n0 1\ntotals: 1\n")


def test_each_phase_sums_every_thread_and_keeps_the_loop_threads_share(tmp_path):
    for number, name in enumerate(("rounds_with_ticks", "rounds", "ticks"), start=1):
        _dump(tmp_path, number, 1, name, 1000 * number)
        _dump(tmp_path, number, 7, name, 10 * number)
    (tmp_path / "callgrind.out-01").write_text("desc: Trigger: Program termination\nsummary: 99\n")
    phases = {p.name: p for p in _read_phases(tmp_path, answers=10, ticks=5)}
    assert phases["rounds"].instructions == 2020 and phases["rounds"].loop_instructions == 2000
    assert phases["rounds"].per_unit == pytest.approx(202.0)
    assert phases["ticks"].per_unit == pytest.approx(3030 / 5)
    assert phases["ticks"].loop_per_unit == pytest.approx(600.0)


def test_a_phase_without_counts_is_a_named_error(tmp_path):
    _dump(tmp_path, 1, 1, "rounds", 5)
    with pytest.raises(BenchError, match=r"no counts for \['rounds_with_ticks', 'ticks'\]"):
        _read_phases(tmp_path, answers=1, ticks=1)


def test_one_robot_keeps_its_id_and_more_get_numbered_ids(robots_dir):
    assert [r.robot_id for r in robots_of(robots_dir / "paper3.toml", 1)] == ["paper3"]
    many = robots_of(robots_dir / "paper3.toml", 3)
    assert [r.robot_id for r in many] == ["paper3-0", "paper3-1", "paper3-2"]
    assert len({r.geometry_key() for r in many}) == 1
