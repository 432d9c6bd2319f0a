"""Every run's per-step data in one .npz per variant (pdqik.bench.paper.rawdata)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pdqik.bench.paper import evaluation as ev
from pdqik.bench.paper import metrics, rawdata
from pdqik.bench.paper.evaluation import PathTrace, RunLabel
from pdqik.bench.paper.plan import build_path
from pdqik.bench.paper.rawdata import NOT_RUN, RunGroup, load_group, save_group
from pdqik.server.core.layout import OUTPUT_EXTRA

LABEL = RunLabel("sqp-dq", "subtraction", 3, "circle", 0)


def trace_of(config: np.ndarray, steps_ns: np.ndarray, completed: bool = True) -> PathTrace:
    k, nx = config.shape
    out = np.zeros((k, nx + OUTPUT_EXTRA))
    out[:, :nx], out[:, nx] = config, 1.0
    return PathTrace(out, np.zeros(k, dtype=np.int64), steps_ns, 1e-6 * k, completed, nx)


def errors_of(k: int) -> ev.StepErrors:
    return ev.StepErrors(np.full(k, 1e-7), np.full((k, 3), 1e-12))


def test_a_group_keeps_every_repetition_and_marks_those_that_repeat_the_first(tmp_path):
    rng = np.random.default_rng(3)
    config = rng.uniform(-1, 1, (5, 6))
    group = RunGroup.create(LABEL, repetitions=3, points=5, step_mm=0.5, length_mm=165.0)
    group.add(0, trace_of(config, np.arange(5, dtype=np.int64) + 1000), errors_of(5))
    group.add(1, trace_of(config, np.arange(5, dtype=np.int64) + 2000), errors_of(5))
    other = config.copy()
    other[2, 1] += 1e-12  # one bit of one angle: not the same run
    group.add(2, trace_of(other, np.arange(5, dtype=np.int64) + 3000), errors_of(5))
    data = load_group(save_group(group, tmp_path))
    assert data["same_as_first"].tolist() == [True, True, False]
    np.testing.assert_array_equal(data["configuration_rad"], config)
    np.testing.assert_array_equal(data["configuration_rad_rep2"], other)
    assert "configuration_rad_rep1" not in data
    assert data["step_ns"][:, 0].tolist() == [1000, 2000, 3000]
    assert (str(data["path"]), int(data["sections"]), float(data["step_mm"])) == ("circle", 3, 0.5)


def test_a_capped_run_and_a_repetition_not_run_are_padded_as_not_run(tmp_path):
    group = RunGroup.create(LABEL, repetitions=2, points=6, step_mm=0.5, length_mm=165.0)
    group.add(0, trace_of(np.zeros((4, 6)), np.full(4, 500, dtype=np.int64), completed=False), errors_of(4))
    data = load_group(save_group(group, tmp_path))
    assert data["step_ns"][0].tolist() == [500] * 4 + [NOT_RUN] * 2
    assert (data["status"][1] == NOT_RUN).all() and data["steps_solved"].tolist() == [4, 0]
    assert data["completed"].tolist() == [False, False] and math.isnan(data["wall_s"][1])
    assert [t.size for t, _ in group.timed_runs()] == [4]


def test_the_description_names_every_key_a_file_holds(tmp_path):
    group = RunGroup.create(LABEL, repetitions=1, points=3, step_mm=0.5, length_mm=165.0)
    group.add(0, trace_of(np.zeros((3, 6)), np.full(3, 500, dtype=np.int64)), errors_of(3))
    data = load_group(save_group(group, tmp_path))
    text = "\n".join(rawdata.describe((tmp_path / f"{group.name}.npz",)))
    for key in data:
        assert f"`{key}`" in text, key
    assert group.name == "3s_circle_sqp-dq_subtraction"


def test_the_metrics_of_a_real_run_are_recomputed_from_its_file(tiny_run):
    runs = {(r.path, r.algorithm, r.constraint, r.repetition): r for r in tiny_run.runs}
    assert len(tiny_run.raw_files) == len(tiny_run.summaries)
    for file in tiny_run.raw_files:
        data = load_group(file)
        key = (str(data["path"]), str(data["algorithm"]), str(data["constraint"]))
        path = build_path(key[0], float(data["total_length_mm"]), float(data["step_mm"]))
        assert data["same_as_first"].all()
        np.testing.assert_allclose(
            data["tip_error_mm"], metrics.tip_error_mm(data["tip_position_mm"], path.positions_mm), atol=1e-12
        )
        theta, phi = data["configuration_rad"][:, 0::2], data["configuration_rad"][:, 1::2]
        for rep, solved in enumerate(data["steps_solved"]):
            record = runs[(*key, rep)]
            assert record.tip_error_mm_mean == pytest.approx(np.mean(data["tip_error_mm"]), rel=1e-12)
            assert record.sbs_squared == pytest.approx(metrics.squared_backbone_smoothness(theta, phi))
            assert record.sbs_eq14 == pytest.approx(metrics.sequential_backbone_smoothness(theta, phi))
            assert record.frequency_hz == pytest.approx(solved / data["wall_s"][rep])
            p99 = metrics.percentiles_us(data["step_ns"][rep, :solved] * 1e-3)["p99"]
            assert record.step_us_p99 == pytest.approx(p99)
            assert record.status_ok == int((data["status"][rep] == 0).sum())
