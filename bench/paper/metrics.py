"""Evaluation metrics of the paper (Wild et al., Section III, Eqs. 13-14).

* Tip error: Euclidean distance between achieved and desired tip positions.
* Orientation error: the paper reports "the difference between actual and
  desired orientation angles" as pitch, yaw and roll. We read this as the
  Z-Y-X Euler angles (yaw about Z, then pitch about Y, then roll about X) of
  the relative rotation ``R_des^T R_act``, in absolute value. Unlike
  subtracting two sets of Euler angles, this is zero exactly when the poses
  agree, is free of angle wrapping and does not depend on the quaternion sign.
* Frequency (Eq. 13): path steps divided by computation time.
* Sequential backbone smoothness (Eq. 14): mean absolute step of the
  configuration angles theta and phi per section and path step; and the
  squared form, sum over sections of squared steps averaged over path steps,
  which is the one that reproduces the paper's SBS values (see ``sbs.py``).
* Timing percentiles for latency reports, in microseconds.
"""

from __future__ import annotations

import math

import numpy as np

from pdqik.bench.errors import MetricsError


def _rows(name: str, value: np.ndarray, width: int) -> np.ndarray:
    """Return ``value`` as a finite float64 (P, width) array; a single row may be 1-D."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width or arr.shape[0] == 0:
        raise MetricsError(
            f"{name} must have shape (P, {width}) with P >= 1; got "
            f"{np.shape(value)}. Pass one row per path step."
        )
    if not np.all(np.isfinite(arr)):
        raise MetricsError(f"{name} contains NaN or inf; check the solver output.")
    return arr


def _same_shape(name_a: str, a: np.ndarray, name_b: str, b: np.ndarray) -> None:
    if a.shape != b.shape:
        raise MetricsError(
            f"{name_a} has shape {a.shape} but {name_b} has {b.shape}; "
            "pass the same number of path steps to both."
        )


def wrap_angle_rad(a: float | np.ndarray) -> float | np.ndarray:
    """Wrap angles into (-pi, pi].

    Args:
        a: Angle(s), rad; scalar or array.

    Returns:
        Same shape as ``a`` (a float for scalar input), rad.
    """
    # pi - mod(pi - a, 2 pi): mod lands in [0, 2 pi), so the result is in
    # (-pi, pi] with +pi kept as +pi and -pi mapped to +pi.
    out = math.pi - np.mod(math.pi - np.asarray(a, dtype=np.float64), 2.0 * math.pi)
    return float(out) if out.ndim == 0 else out


def tip_error_mm(achieved_mm: np.ndarray, desired_mm: np.ndarray) -> np.ndarray:
    """Euclidean tip position error per path step.

    Args:
        achieved_mm: (P, 3) achieved tip positions, mm.
        desired_mm: (P, 3) desired tip positions, mm.

    Returns:
        (P,) distances, mm.
    """
    act = _rows("achieved_mm", achieved_mm, 3)
    des = _rows("desired_mm", desired_mm, 3)
    _same_shape("achieved_mm", act, "desired_mm", des)
    return np.linalg.norm(act - des, axis=1)


def _unit_quaternions(name: str, value: np.ndarray) -> np.ndarray:
    quat = _rows(name, value, 4)
    norm = np.linalg.norm(quat, axis=1)
    if np.any(norm < 1e-12):
        raise MetricsError(
            f"{name} has a zero quaternion at row {int(np.argmin(norm))}; pass unit quaternions (w, x, y, z)."
        )
    return quat / norm[:, None]


def orientation_error_rad(achieved_wxyz: np.ndarray, desired_wxyz: np.ndarray) -> np.ndarray:
    """Absolute pitch, yaw and roll of the rotation from desired to achieved.

    The relative quaternion ``q = conj(q_des) * q_act`` (the rotation
    ``R_des^T R_act``) is split into Z-Y-X Euler angles, yaw about Z, pitch
    about Y, roll about X. Working on the relative quaternion keeps tiny
    errors (the paper reports ~1e-8 rad) accurate, where ``arccos`` of matrix
    entries would lose them. All formulas are quadratic in q, so q and -q
    give the same answer. Inputs are normalised first.

    Args:
        achieved_wxyz: (P, 4) achieved tip quaternions, w first.
        desired_wxyz: (P, 4) desired tip quaternions, w first.

    Returns:
        (P, 3) columns ``|pitch|, |yaw|, |roll|``, rad.
    """
    act = _unit_quaternions("achieved_wxyz", achieved_wxyz)
    des = _unit_quaternions("desired_wxyz", desired_wxyz)
    _same_shape("achieved_wxyz", act, "desired_wxyz", des)
    aw, ax, ay, az = des[:, 0], -des[:, 1], -des[:, 2], -des[:, 3]  # conjugate
    bw, bx, by, bz = act.T
    w = aw * bw - ax * bx - ay * by - az * bz
    x = aw * bx + ax * bw + ay * bz - az * by
    y = aw * by - ax * bz + ay * bw + az * bx
    z = aw * bz + ax * by - ay * bx + az * bw
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.abs(np.column_stack([pitch, yaw, roll]))


def _prepend_start(
    theta: np.ndarray, phi: np.ndarray, theta0: np.ndarray | None, phi0: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """Put the initial configuration (if given) in front of the (P, n) angle rows."""
    if (theta0 is None) != (phi0 is None):
        raise MetricsError("give both theta0_rad and phi0_rad, or neither.")
    if theta0 is None or phi0 is None:  # both None (the check above)
        return theta, phi
    start_t = np.asarray(theta0, dtype=np.float64).reshape(1, -1)
    start_p = np.asarray(phi0, dtype=np.float64).reshape(1, -1)
    if start_t.shape[1] != theta.shape[1] or start_p.shape[1] != theta.shape[1]:
        raise MetricsError(
            f"theta0_rad/phi0_rad need {theta.shape[1]} entries (one per "
            f"section); got {np.size(theta0)} and {np.size(phi0)}."
        )
    return np.vstack([start_t, theta]), np.vstack([start_p, phi])


def _angle_steps(
    theta_rad: np.ndarray,
    phi_rad: np.ndarray,
    theta0_rad: np.ndarray | None,
    phi0_rad: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray]:
    """The (K, n) steps of theta and of phi (wrapped into (-pi, pi]) between consecutive rows, rad.

    Raises:
        MetricsError: bad shapes, non-finite angles, or fewer than one difference.
    """
    theta = np.asarray(theta_rad, dtype=np.float64)
    phi = np.asarray(phi_rad, dtype=np.float64)
    if theta.ndim != 2 or theta.size == 0:
        raise MetricsError(
            f"theta_rad must have shape (P, n) with P, n >= 1; got {theta.shape}. Pass one row per path step."
        )
    _same_shape("theta_rad", theta, "phi_rad", phi)
    theta, phi = _prepend_start(theta, phi, theta0_rad, phi0_rad)
    if theta.shape[0] < 2:
        raise MetricsError(
            "one path step and no initial configuration give no differences; "
            "pass theta0_rad and phi0_rad or at least two steps."
        )
    if not (np.all(np.isfinite(theta)) and np.all(np.isfinite(phi))):
        raise MetricsError("theta/phi contain NaN or inf; check the solver output.")
    return np.diff(theta, axis=0), np.asarray(wrap_angle_rad(np.diff(phi, axis=0)))


def sequential_backbone_smoothness(
    theta_rad: np.ndarray,
    phi_rad: np.ndarray,
    theta0_rad: np.ndarray | None = None,
    phi0_rad: np.ndarray | None = None,
) -> float:
    """Sequential backbone smoothness, Eq. 14 of the paper as printed.

    ``SBS = 1/(n K) sum_k sum_i (|dtheta_i(k)| + |dphi_i(k)|)`` where
    ``dphi`` is wrapped into (-pi, pi] first (the "mod 2 pi" of Eq. 10), so
    a phi step across +-pi counts as the short way round. With the initial
    configuration ``(theta0, phi0)`` the first step compares with it and
    K = P; without it the sum runs over the P - 1 differences and K = P - 1.

    Args:
        theta_rad: (P, n) bending angles per path step and section, rad.
        phi_rad: (P, n) bending-plane angles, rad.
        theta0_rad: (n,) initial bending angles, rad, or None.
        phi0_rad: (n,) initial bending-plane angles, rad, or None.

    Returns:
        SBS, rad per section per step.
    """
    d_theta, d_phi = _angle_steps(theta_rad, phi_rad, theta0_rad, phi0_rad)
    return float((np.abs(d_theta).sum() + np.abs(d_phi).sum()) / d_theta.size)


def squared_backbone_smoothness(
    theta_rad: np.ndarray,
    phi_rad: np.ndarray,
    theta0_rad: np.ndarray | None = None,
    phi0_rad: np.ndarray | None = None,
) -> float:
    """SBS as sum over sections of squared steps, averaged over the path steps.

    ``SBS2 = 1/K sum_k sum_i (dtheta_i(k)^2 + dphi_i(k)^2)``, with ``dphi``
    wrapped and K counted as in ``sequential_backbone_smoothness``. Squared
    steps are what the cost function Eq. 11 sums; this form reproduces the
    paper's SBS values where Eq. 14 as printed cannot (``sbs.py``).

    Args:
        theta_rad: (P, n) bending angles per path step and section, rad.
        phi_rad: (P, n) bending-plane angles, rad.
        theta0_rad: (n,) initial bending angles, rad, or None.
        phi0_rad: (n,) initial bending-plane angles, rad, or None.

    Returns:
        SBS2, rad^2 per step (summed over the sections).
    """
    d_theta, d_phi = _angle_steps(theta_rad, phi_rad, theta0_rad, phi0_rad)
    return float((np.square(d_theta).sum() + np.square(d_phi).sum()) / d_theta.shape[0])


def frequency_hz(steps: int, seconds: float) -> float:
    """Update rate, Eq. 13: path steps solved per second of computation.

    Args:
        steps: Number of path steps P, integer >= 1.
        seconds: Total computation time, s, finite and > 0.

    Returns:
        Frequency, Hz.
    """
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise MetricsError(
            f"steps must be an integer >= 1; got {steps!r}. Pass the number of path steps solved."
        )
    # Only real numbers: a string such as "1" is a caller bug, not a duration.
    numeric = isinstance(seconds, (int, float, np.integer, np.floating)) and not isinstance(seconds, bool)
    duration = float(seconds) if numeric else math.nan
    if not math.isfinite(duration) or duration <= 0.0:
        raise MetricsError(
            f"seconds must be finite and > 0; got {seconds!r}. "
            "Pass the wall-clock time for all steps, in seconds."
        )
    return int(steps) / duration


_UNIT_TO_US = {"us": 1.0, "s": 1e6}


def percentiles_us(samples_us: np.ndarray, *, unit: str = "us") -> dict[str, float]:
    """Latency summary in microseconds.

    Samples are microseconds by default; pass ``unit="s"`` for seconds (they
    are converted). Percentiles use numpy's default linear interpolation.

    Args:
        samples_us: (N,) non-negative latencies, microseconds (or seconds).
        unit: ``"us"`` or ``"s"``, the unit of ``samples_us``.

    Returns:
        ``{"p50", "p99", "p999", "max", "mean"}``, all in microseconds.
    """
    if unit not in _UNIT_TO_US:
        raise MetricsError(f"unit must be 'us' or 's'; got {unit!r}.")
    data = np.asarray(samples_us, dtype=np.float64).ravel() * _UNIT_TO_US[unit]
    if data.size == 0:
        raise MetricsError("samples_us is empty; pass at least one latency sample.")
    if not np.all(np.isfinite(data)) or np.any(data < 0.0):
        raise MetricsError(
            "samples_us must be finite and >= 0; a negative or NaN latency means the timer was read wrongly."
        )
    p50, p99, p999 = np.percentile(data, [50.0, 99.0, 99.9])
    return {
        "p50": float(p50),
        "p99": float(p99),
        "p999": float(p999),
        "max": float(data.max()),
        "mean": float(data.mean()),
    }
