"""docs/viewer.md is true: its Python block reads a real recording back with what the [viewer]
extra installs, one row per frame on the answer timeline."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from pdqik.proto.status import WireStatus
from pdqik.server.viewer.frame_ring import Frame
from pdqik.server.viewer.options import ViewerOptions
from pdqik.server.viewer.viewer import Viewer

REPO = Path(__file__).resolve().parents[2]
DOC = (REPO / "docs" / "viewer.md").read_text(encoding="utf-8")
FRAMES = 12
POSE = (19.8, 0.0, 148.5, 1.0, 0.0, 0.0, 0.0)


def _python_block(after: str) -> str:
    found = re.search(rf"## {after}\n.*?```python\n(.*?)```", DOC, re.DOTALL)
    assert found is not None, f"no python block under '## {after}' in docs/viewer.md"
    return found[1]


@pytest.fixture(scope="module")
def recording(tmp_path_factory, paper_robot) -> Path:
    """FRAMES frames of the paper's robot, two answers per tick, the fifth EXPIRED (NaN errors)."""
    path = tmp_path_factory.mktemp("viewer-md") / "run.rrd"
    with Viewer.start([paper_robot], ViewerOptions(mode="save", path=path)) as viewer:
        for i in range(FRAMES):
            status = WireStatus.EXPIRED if i == 4 else WireStatus.OK
            error = float("nan") if i == 4 else 0.001
            frame = Frame(
                i + 1,
                i // 2,
                1_000_000 * i,
                int(status),
                i == 4,
                0.0 if i == 4 else 40.0,
                90.0,
                error,
                error,
                [0.1, 0.2] * 3,
                POSE,
                POSE,
            )
            assert viewer.record(0, frame)
        assert viewer.close()["frames_recorded"] == FRAMES
    return path


def test_the_pages_python_block_reads_one_row_per_frame_on_the_answer_timeline(recording, capsys):
    code = _python_block("Reading a recording from Python").replace("out/run.rrd", str(recording))
    namespace: dict = {}
    exec(compile(code, "docs/viewer.md", "exec"), namespace)
    solve = namespace["solve"]
    assert solve["answer"].tolist() == list(range(1, FRAMES + 1))  # each frame its own value
    assert solve["tick"].tolist() == [i // 2 for i in range(FRAMES)]  # two answers share a tick
    values = [v[0] for v in solve["/robots/paper3/timing/solve_us:Scalars:scalars"]]
    assert values == [0.0 if i == 4 else 40.0 for i in range(FRAMES)]
    assert "answer" in capsys.readouterr().out
