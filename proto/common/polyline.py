"""Uniform arc-length sampling of polylines and parametric curves, and the checks of its step.

A length ``S`` is cut into ``N = round(S / step_mm)`` equal pieces (at most ``MAX_POINTS``),
so the spacing is ``S / N`` and both end points are kept exactly. Three ways in: a dense
polyline resampled by linear interpolation (``resample_uniform``), a curve ``u -> point``
sampled with every point on the curve (``sample_curve``), and straight segments whose
vertices are all samples (``straight_polyline``). The target paths (``target_paths``) are
built from these.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import numpy as np

from pdqik.common.errors import PathError

MAX_POINTS = 5_000_000  # refuse paths that would exhaust memory
_OVERSAMPLE = 4  # dense samples per output step for resampling
_MAX_DENSE = 4_000_000


def positive_finite(name: str, value: object, hint: str) -> float:
    """Return ``value`` as a float, or raise PathError unless finite and > 0.

    Args:
        name: The parameter's name, for the message.
        value: What was passed.
        hint: What to pass instead, appended to the message.

    Raises:
        PathError: ``value`` is no number, a bool, not finite, or <= 0.
    """
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        number = math.nan
    if isinstance(value, bool) or not math.isfinite(number) or number <= 0.0:
        raise PathError(f"{name} must be a finite number > 0; got {value!r}. {hint}")
    return number


def check_step(step_mm: object) -> float:
    """Return the spacing ``step_mm`` as a float.

    Raises:
        PathError: ``step_mm`` is not a finite number > 0.
    """
    return positive_finite("step_mm", step_mm, "Pass the spacing in mm, e.g. 0.01 (the paper's).")


def segment_count(length_mm: float, step_mm: float) -> int:
    """Number of equal pieces of about ``step_mm`` in ``length_mm`` (at least 1).

    Raises:
        PathError: More than ``MAX_POINTS`` pieces; the message names the finest step allowed.
    """
    count = max(1, round(length_mm / step_mm))
    if count > MAX_POINTS:
        raise PathError(
            f"step_mm={step_mm!r} would give {count} points for {length_mm:.6g} mm of path; "
            f"the limit is {MAX_POINTS}. Use a step of at least {length_mm / MAX_POINTS:.3g} mm."
        )
    return count


def _polyline_length(points: np.ndarray) -> np.ndarray:
    """Cumulative chord length (M,) of a polyline (M, D), starting at 0."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return np.concatenate(([0.0], np.cumsum(seg)))


def resample_uniform(points_mm: np.ndarray, step_mm: float) -> np.ndarray:
    """Resample a dense polyline at uniform arc-length spacing.

    The polyline's chord length ``S`` is cut into ``N = round(S / step_mm)``
    equal pieces and the ``N + 1`` points are placed by linear interpolation,
    so both end points are kept exactly (a closed polyline stays closed).

    Args:
        points_mm: (M, D) vertices, M >= 2, mm.
        step_mm: Target spacing along the polyline, mm.

    Returns:
        (N + 1, D) float64 points, C-contiguous.

    Raises:
        PathError: Bad shape, non-finite vertices, zero length or bad step.
    """
    step = check_step(step_mm)
    pts = np.asarray(points_mm, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[0] < 2 or not np.all(np.isfinite(pts)):
        raise PathError(
            f"points_mm must be a finite (M, D) array with M >= 2; got shape "
            f"{pts.shape}. Pass the dense polyline vertices row by row."
        )
    keep = np.concatenate(([True], np.any(np.diff(pts, axis=0) != 0.0, axis=1)))
    pts = pts[keep]  # np.interp needs strictly increasing arc length
    if pts.shape[0] < 2:
        raise PathError("points_mm has zero length (all vertices equal); pass a real polyline.")
    s = _polyline_length(pts)
    s_new = np.linspace(0.0, s[-1], segment_count(s[-1], step) + 1)
    out = np.column_stack([np.interp(s_new, s, pts[:, d]) for d in range(pts.shape[1])])
    return np.ascontiguousarray(out)


def sample_curve(curve: Callable[[np.ndarray], np.ndarray], step: float) -> np.ndarray:
    """Sample ``curve(u)``, u in [0, 1], at uniform arc length.

    Instead of interpolating positions (which would cut corners onto chords),
    the curve parameter is interpolated against cumulative arc length and the
    curve is evaluated again, so every output point lies exactly on the curve.

    Args:
        curve: Maps (K,) parameters in [0, 1] to (K, D) points, mm.
        step: Arc-length spacing, mm (already checked).

    Returns:
        (N + 1, D) points, the first and last exactly ``curve(0)`` and ``curve(1)``.
    """
    coarse_len = _polyline_length(curve(np.linspace(0.0, 1.0, 4097)))[-1]
    n_dense = int(min(max(_OVERSAMPLE * segment_count(coarse_len, step), 4096), _MAX_DENSE))
    u = np.linspace(0.0, 1.0, n_dense + 1)
    s = _polyline_length(curve(u))
    u_new = np.interp(np.linspace(0.0, s[-1], segment_count(s[-1], step) + 1), s, u)
    u_new[0], u_new[-1] = 0.0, 1.0  # hit the analytic end points exactly
    return curve(u_new)


def straight_polyline(vertices: np.ndarray, step: float) -> np.ndarray:
    """Sample straight segments between ``vertices`` so every vertex is a sample.

    Keeping corners as samples matters: a resampled point straddling a 90 deg
    corner would sit up to 29 % closer than ``step`` to its neighbour.

    Args:
        vertices: (V, D) segment end points, V >= 2, mm.
        step: Spacing along each segment, mm (already checked); each segment is cut into
            its own number of equal pieces.

    Returns:
        The samples, every vertex among them, the last vertex last.
    """
    pieces = []
    for start, end in itertools.pairwise(vertices):
        count = segment_count(float(np.linalg.norm(end - start)), step)
        frac = np.arange(count)[:, None] / count
        pieces.append(start + frac * (end - start))
    pieces.append(vertices[-1:])
    return np.concatenate(pieces)
