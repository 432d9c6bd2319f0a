"""Behaviour of uniform arc-length sampling (pdqik.common.polyline)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pdqik.common import polyline
from pdqik.common.errors import PathError


def _smooth_random_curve(seed: int, count: int) -> np.ndarray:
    """A seeded random smooth 3D curve as a dense polyline of ``count`` vertices, mm."""
    rng = np.random.default_rng(seed)
    waves = np.sin(2.0 * np.pi * np.outer(np.linspace(0.0, 1.0, count), [1.0, 2.0, 3.0]))  # (count, 3)
    amplitudes = rng.normal(size=(3, 3)) * 20.0 / np.array([[1.0], [2.0], [3.0]])  # per wave, per axis
    return waves @ amplitudes


def test_resample_uniform_keeps_ends_and_spaces_points_evenly():
    rng = np.random.default_rng(7)
    dense = np.cumsum(rng.uniform(0.0, 1.0, size=(200, 3)), axis=0)
    out = polyline.resample_uniform(dense, 0.5)
    np.testing.assert_array_equal(out[0], dense[0])
    np.testing.assert_allclose(out[-1], dense[-1])
    length = np.linalg.norm(np.diff(dense, axis=0), axis=1).sum()
    assert len(out) == round(length / 0.5) + 1
    assert out.dtype == np.float64 and out.flags.c_contiguous


def test_resample_uniform_of_a_seeded_random_curve_is_uniform_within_half_a_percent():
    dense = _smooth_random_curve(seed=11, count=20_001)
    out = polyline.resample_uniform(dense, 0.5)
    chords = np.linalg.norm(np.diff(out, axis=0), axis=1)
    length = np.linalg.norm(np.diff(dense, axis=0), axis=1).sum()
    spacing = length / (len(out) - 1)
    assert abs(spacing - 0.5) <= 0.5 / (2 * (len(out) - 1)) + 1e-12
    np.testing.assert_allclose(chords, spacing, rtol=5e-3)


def test_resample_uniform_tolerates_a_repeated_vertex():
    points = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 0, 0], [3.0, 0, 0]])
    line = polyline.resample_uniform(points, 0.25)
    np.testing.assert_allclose(line[:, 0], np.linspace(0.0, 3.0, 13))


def test_resample_uniform_refuses_too_few_or_all_equal_vertices():
    with pytest.raises(PathError, match="points_mm must be a finite"):
        polyline.resample_uniform(np.zeros((1, 3)), 0.1)
    with pytest.raises(PathError, match="points_mm has zero length"):
        polyline.resample_uniform(np.ones((4, 2)), 0.1)


@pytest.mark.parametrize("step", [0.0, -0.5, math.nan, math.inf, True, "fine"])
def test_a_bad_step_is_named_in_the_error(step):
    with pytest.raises(PathError, match=r"step_mm must be a finite number > 0; got"):
        polyline.resample_uniform(np.array([[0.0, 0.0], [1.0, 0.0]]), step)


def test_segment_count_rounds_gives_at_least_one_piece_and_refuses_huge_paths():
    assert polyline.segment_count(10.0, 3.0) == 3
    assert polyline.segment_count(0.1, 1.0) == 1
    with pytest.raises(PathError, match=r"the limit is 5000000\. Use a step of at least 2e-06 mm"):
        polyline.segment_count(10.0, 1e-7)


def test_sample_curve_puts_every_point_on_the_curve_evenly_spaced():
    radius = 30.0

    def arc(u: np.ndarray) -> np.ndarray:  # a half circle, not uniform in u
        angle = math.pi * u**2
        return np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])

    out = polyline.sample_curve(arc, 0.1)
    np.testing.assert_allclose(np.hypot(out[:, 0], out[:, 1]), radius, rtol=1e-12)
    np.testing.assert_array_equal(out[0], arc(np.array([0.0]))[0])
    np.testing.assert_array_equal(out[-1], arc(np.array([1.0]))[0])
    assert len(out) == round(math.pi * radius / 0.1) + 1
    chords = np.linalg.norm(np.diff(out, axis=0), axis=1)
    assert chords.max() - chords.min() <= 1e-3 * 0.1


def test_straight_polyline_keeps_every_vertex_as_a_sample():
    vertices = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.38], [0.0, 0.38]])
    out = polyline.straight_polyline(vertices, 0.1)
    assert len(out) == 10 + 4 + 10 + 1
    for vertex in vertices:
        assert np.any(np.all(out == vertex, axis=1)), vertex
    chords = np.linalg.norm(np.diff(out, axis=0), axis=1)
    np.testing.assert_allclose(chords[:10], 0.1)
    np.testing.assert_allclose(chords[10:14], 0.095)
