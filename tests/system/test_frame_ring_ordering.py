"""The frame ring's ordered accesses compile to release and acquire instructions where the CPU
reorders (aarch64), checked on the code a cross compiler makes of csrc/pdq_ring.c."""

from __future__ import annotations

import re
import subprocess

import pytest
from debian import ensure_program

from pdqik.server.viewer.frame_ring import ring_source

pytestmark = pytest.mark.system


def _function(asm: str, name: str) -> str:
    start = asm.index(f"\n{name}:")
    end = asm.find("\t.size\t" + name, start)
    return asm[start:end]


def test_the_ring_publishes_with_store_release_and_reads_with_load_acquire_on_aarch64(tmp_path):
    cc = ensure_program(("aarch64-linux-gnu-gcc",), "gcc-aarch64-linux-gnu")
    src = tmp_path / "pdq_ring.c"
    src.write_text(ring_source(), encoding="utf-8")
    done = subprocess.run(
        [cc, "-O2", "-S", "-o", "-", str(src)], capture_output=True, text=True, timeout=120, check=False
    )
    assert done.returncode == 0, done.stderr
    write = _function(done.stdout, "pdq_ring_write")
    assert len(re.findall(r"\bldar\b", write)) == 1  # the consumer's tail, before the slot is reused
    assert len(re.findall(r"\bstlr\b", write)) == 2  # the stamp after the record, then head
    assert re.search(r"\bldar\b", _function(done.stdout, "pdq_ring_head"))
    assert re.search(r"\bstlr\b", _function(done.stdout, "pdq_ring_set_tail"))
