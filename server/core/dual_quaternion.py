"""Unit quaternions and dual quaternions, stored flat as [rw, rx, ry, rz, dw, dx, dy, dz].

A rigid transform (R, t) is q = r + eps d with r the rotation quaternion and d = 1/2 (0, t) r;
t = 2 d r*. The products are written on plain sequences so that the same code serves floats
(numpy / math) and CasADi symbols; the numpy-facing helpers return float64 arrays.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from pdqik.proto.pose import QUATERNION_NORM_TOLERANCE
from pdqik.server.core.errors import InvalidPoseError

IDENTITY_DQ = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])


def quat_mul(a: Sequence, b: Sequence) -> list:
    """Hamilton product a b of two quaternions (w, x, y, z)."""
    aw, ax, ay, az = a[0], a[1], a[2], a[3]
    bw, bx, by, bz = b[0], b[1], b[2], b[3]
    return [
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ]


def quat_conj(q: Sequence) -> list:
    """Conjugate (w, -x, -y, -z): the inverse of a unit quaternion."""
    return [q[0], -q[1], -q[2], -q[3]]


def dq_mul(a: Sequence, b: Sequence) -> list:
    """Dual quaternion product a (x) b: (ra + eps da)(rb + eps db) = ra rb + eps (ra db + da rb)."""
    ra, da, rb, db = a[0:4], a[4:8], b[0:4], b[4:8]
    real = quat_mul(ra, rb)
    d1, d2 = quat_mul(ra, db), quat_mul(da, rb)
    return real + [d1[k] + d2[k] for k in range(4)]


def dq_conj(q: Sequence) -> list:
    """Quaternion conjugate of both parts: the inverse of a unit dual quaternion."""
    return quat_conj(q[0:4]) + quat_conj(q[4:8])


def dq_divide(a: Sequence, b: Sequence) -> list:
    """The division of Eq. 15, a / b = a (x) b^-1, for unit dual quaternions (b^-1 = conjugate)."""
    return dq_mul(a, dq_conj(b))


def dq_from_pose(
    position_mm: Sequence[float] | np.ndarray, orientation_wxyz: Sequence[float] | np.ndarray
) -> np.ndarray:
    """Unit dual quaternion of a pose (position in mm, unit quaternion w, x, y, z)."""
    r = [float(v) for v in orientation_wxyz]
    t = [0.0, float(position_mm[0]), float(position_mm[1]), float(position_mm[2])]
    d = [0.5 * v for v in quat_mul(t, r)]
    return np.array(r + d)


def dq_to_pose(q: Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position (mm) and orientation quaternion (w, x, y, z) of a unit dual quaternion."""
    r = [float(v) for v in q[0:4]]
    t = quat_mul([2.0 * float(v) for v in q[4:8]], quat_conj(r))
    return np.array(t[1:4]), np.array(r)


def dq_normalize(q: Sequence[float]) -> np.ndarray:
    """Nearest unit dual quaternion: scales the real part to norm 1 and removes from the dual
    part its component along the real part, so that r . d = 0 (the dual-part constraint)."""
    arr = np.asarray(q, dtype=float)
    norm = float(np.linalg.norm(arr[:4]))
    if not math.isfinite(norm) or norm == 0.0:
        raise InvalidPoseError(
            f"cannot normalise a dual quaternion whose real part has norm {norm!r}; "
            "the real part must be a non-zero finite quaternion"
        )
    r = arr[:4] / norm
    d = arr[4:] / norm
    d = d - float(np.dot(r, d)) * r
    return np.concatenate([r, d])


def align_sign(q: Sequence[float], reference: Sequence[float]) -> np.ndarray:
    """q or -q, whichever has a real part on the same side as reference's.

    q and -q are the same transform; the index-wise subtraction of Eq. 12 needs the sign that is
    closest to the current solution, or it asks the solver to travel to the other cover.
    """
    arr = np.asarray(q, dtype=float)
    return -arr if float(np.dot(arr[:4], np.asarray(reference, dtype=float)[:4])) < 0.0 else arr.copy()


def same_transform(a: Sequence[float], b: Sequence[float], tol: float = 1e-12) -> bool:
    """True when a and b encode the same transform (a == b or a == -b) to within tol."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return bool(min(np.max(np.abs(x - y)), np.max(np.abs(x + y))) <= tol)


def validated_unit_quaternion(wxyz: Sequence[float], tol: float = QUATERNION_NORM_TOLERANCE) -> np.ndarray:
    """The quaternion normalised, after checking that it is finite and within tol of unit norm.

    Raises:
        InvalidPoseError: a component is not finite, or | |q| - 1 | > tol.
    """
    q = np.asarray(wxyz, dtype=float)
    if q.shape != (4,):
        raise InvalidPoseError(f"orientation must have 4 components (w, x, y, z), got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise InvalidPoseError(f"orientation {q.tolist()} has a non-finite component; send finite numbers")
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > tol:
        raise InvalidPoseError(
            f"orientation norm {norm:.6g} is outside 1 +/- {tol:g}; send a unit quaternion (w, x, y, z)"
        )
    return q / norm


def rotation_angle_rad(a_wxyz: Sequence[float], b_wxyz: Sequence[float]) -> float:
    """Angle of the rotation between two unit quaternions, rad, in [0, pi] (sign-invariant)."""
    c = abs(float(np.dot(np.asarray(a_wxyz, dtype=float), np.asarray(b_wxyz, dtype=float))))
    return 2.0 * math.acos(min(1.0, c))


def quat_to_matrix(q: Sequence[float]) -> np.ndarray:
    """3x3 rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = (float(v) for v in q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a 3x3 rotation matrix (Shepperd's method)."""
    tr = float(m[0, 0] + m[1, 1] + m[2, 2])
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = [0.0] * 4
        q[0] = (m[k, j] - m[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + k] = (m[k, i] + m[i, k]) / s
    arr = np.array(q)
    return -arr if arr[0] < 0 else arr
