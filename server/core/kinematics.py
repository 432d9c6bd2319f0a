"""Piecewise-constant-curvature (PCC) forward kinematics: transforms (Eq. 1-3), dual quaternions
(Eq. 4-8) and sampled backbones, numerically and as CasADi expressions for the generated solvers.

A configuration is (theta_i, phi_i) per section, base to tip, in rad: theta bends the section in
the plane at angle phi about its base Z axis. Each section's frame is Rz(phi) Ry(theta) Rz(-phi)
(Bishop's frame, no twist). Eq. 2 as printed in the text copy of the paper has four wrong entries;
the matrix here is derived from that product, which Eq. 4-7 encode correctly.

theta = 0 is the straight section: every l/theta factor is written with sinc(x) = sin(x)/x, which
is evaluated from its Taylor series near 0, so nothing divides by zero.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from pdqik.server.core.dual_quaternion import dq_mul, dq_to_pose
from pdqik.server.core.errors import InvalidConfigurationError
from pdqik.server.core.robot import RobotModel

SINC_SERIES_BOUND = 1e-2  # |x| below this: 4-term series, truncation error < x^8/9! < 3e-22


def sinc(x: float) -> float:
    """sin(x)/x, exact to machine precision at and near 0."""
    if abs(x) < SINC_SERIES_BOUND:
        x2 = x * x
        return 1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0))
    return math.sin(x) / x


def sinc_symbolic(x: Any) -> Any:
    """sinc for CasADi expressions: the same series branch, and no 0/0 in either branch's derivative."""
    import casadi as ca

    small = ca.fabs(x) < SINC_SERIES_BOUND
    x2 = x * x
    series = 1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0))
    safe = ca.if_else(small, 1.0, x)
    return ca.if_else(small, series, ca.sin(safe) / safe)


class _FloatOps:
    sin = staticmethod(math.sin)
    cos = staticmethod(math.cos)
    sinc = staticmethod(sinc)


class _CasadiOps:
    @staticmethod
    def sin(x: Any) -> Any:
        import casadi as ca

        return ca.sin(x)

    @staticmethod
    def cos(x: Any) -> Any:
        import casadi as ca

        return ca.cos(x)

    sinc = staticmethod(sinc_symbolic)


def section_dq(theta: Any, phi: Any, length_mm: float, ops: Any = _FloatOps) -> list:
    """Dual quaternion of one section, Eq. 4-7: q_tr1(phi) (x) q_tr2(theta) (x) q_tr3(-phi).

    The dual part of Eq. 5, (l / theta) sin(theta / 2), is written (l / 2) sinc(theta / 2).
    """
    ch, sh = ops.cos(phi / 2), ops.sin(phi / 2)
    q1 = [ch, 0.0, 0.0, sh, 0.0, 0.0, 0.0, 0.0]
    q2 = [
        ops.cos(theta / 2),
        0.0,
        ops.sin(theta / 2),
        0.0,
        0.0,
        0.0,
        0.0,
        0.5 * length_mm * ops.sinc(theta / 2),
    ]
    q3 = [ch, 0.0, 0.0, -sh, 0.0, 0.0, 0.0, 0.0]
    return dq_mul(dq_mul(q1, q2), q3)


def section_dq_closed(theta: Any, phi: Any, length_mm: float, ops: Any = _FloatOps) -> list:
    """The product of Eq. 4-7 in closed form, half the operations of the literal product.

    The real part is the rotation by theta about Rz(phi) Y = (-sin phi, cos phi, 0); the dual part of
    q_tr2 lies along Z, which commutes with q_tr1 and q_tr3 = q_tr1^-1, so it passes through unchanged.
    """
    c, s = ops.cos(theta / 2), ops.sin(theta / 2)
    return [c, -ops.sin(phi) * s, ops.cos(phi) * s, 0.0, 0.0, 0.0, 0.0, 0.5 * length_mm * ops.sinc(theta / 2)]


def chain_dq(config: Sequence, lengths_mm: Sequence[float], ops: Any = _FloatOps) -> list:
    """Tip dual quaternion, Eq. 8: the product of every section's dual quaternion, base first.

    Args:
        config: Flat (theta_1, phi_1, ..., theta_n, phi_n), rad.
        lengths_mm: Section lengths, mm.
    """
    q = section_dq(config[0], config[1], lengths_mm[0], ops)
    for i in range(1, len(lengths_mm)):
        q = dq_mul(q, section_dq(config[2 * i], config[2 * i + 1], lengths_mm[i], ops))
    return q


def chain_dq_symbolic(config: Any, lengths_mm: Sequence[float]) -> list:
    """Eq. 8 on a CasADi vector (theta_1, phi_1, ...) with the closed-form sections; 8 expressions."""
    q = section_dq_closed(config[0], config[1], lengths_mm[0], _CasadiOps)
    for i in range(1, len(lengths_mm)):
        q = dq_mul(q, section_dq_closed(config[2 * i], config[2 * i + 1], lengths_mm[i], _CasadiOps))
    return q


def section_transform_closed(
    theta: Any, phi: Any, length_mm: float, ops: Any = _FloatOps
) -> tuple[list, list]:
    """One section's transform, Eq. 1-3, entry by entry: (R as 3 rows of 3, t as 3).

    R = Rz(phi) Ry(theta) Rz(-phi) written out (Eq. 2 as printed has four wrong entries; these are
    the product's), t = l (c phi (theta/2) sinc^2(theta/2), s phi (theta/2) sinc^2(theta/2), sinc(theta))
    = Eq. 1 without the l / theta factor. Works on floats and on CasADi symbols (``ops``).
    """
    cp, sp, ct, st = ops.cos(phi), ops.sin(phi), ops.cos(theta), ops.sin(theta)
    v = ct - 1.0
    rot = [
        [cp * cp * v + 1.0, sp * cp * v, cp * st],
        [sp * cp * v, sp * sp * v + 1.0, sp * st],
        [-cp * st, -sp * st, ct],
    ]
    half = ops.sinc(0.5 * theta)
    bend = 0.5 * theta * half * half
    return rot, [length_mm * cp * bend, length_mm * sp * bend, length_mm * ops.sinc(theta)]


def chain_transform(config: Sequence, lengths_mm: Sequence[float], ops: Any = _FloatOps) -> tuple[list, list]:
    """Tip transform of the chain, base first: (R as 3 rows of 3, t as 3), the HTM product of Eq. 3.

    Each section's proximal frame is the previous one's distal frame: R = R_a R_b, t = t_a + R_a t_b.
    """
    rot, pos = section_transform_closed(config[0], config[1], lengths_mm[0], ops)
    for i in range(1, len(lengths_mm)):
        rb, pb = section_transform_closed(config[2 * i], config[2 * i + 1], lengths_mm[i], ops)
        pos = [pos[r] + sum(rot[r][k] * pb[k] for k in range(3)) for r in range(3)]
        rot = [[sum(rot[r][k] * rb[k][c] for k in range(3)) for c in range(3)] for r in range(3)]
    return rot, pos


def chain_transform_symbolic(config: Any, lengths_mm: Sequence[float]) -> tuple[list, list]:
    """``chain_transform`` on a CasADi vector (theta_1, phi_1, ...): 9 + 3 expressions."""
    return chain_transform(config, lengths_mm, _CasadiOps)


def section_transform(theta: float, phi: float, length_mm: float) -> np.ndarray:
    """Homogeneous transform of one section, Eq. 1-3, R = Rz(phi) Ry(theta) Rz(-phi).

    t = (l / theta) (c phi (1 - c theta), s phi (1 - c theta), s theta)
      = l (c phi (theta/2) sinc^2(theta/2), s phi (theta/2) sinc^2(theta/2), sinc(theta)).
    """
    cp, sp, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    rz = np.array([[cp, -sp, 0.0], [sp, cp, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[ct, 0.0, st], [0.0, 1.0, 0.0], [-st, 0.0, ct]])
    t = np.eye(4)
    t[:3, :3] = rz @ ry @ rz.T
    bend = 0.5 * theta * sinc(0.5 * theta) ** 2
    t[:3, 3] = length_mm * np.array([cp * bend, sp * bend, sinc(theta)])
    return t


def _checked_config(robot: RobotModel, config: Sequence[float] | np.ndarray) -> np.ndarray:
    x = np.asarray(config, dtype=float).reshape(-1)
    if x.shape != (2 * robot.n_sections,):
        raise InvalidConfigurationError(
            f"configuration has {x.size} values, robot {robot.robot_id!r} needs {2 * robot.n_sections} "
            "(theta_1, phi_1, ..., theta_n, phi_n in rad)"
        )
    if not np.all(np.isfinite(x)):
        raise InvalidConfigurationError(f"configuration {x.tolist()} has a non-finite value")
    return x


def forward_transforms(robot: RobotModel, config: Sequence[float] | np.ndarray) -> np.ndarray:
    """Base-frame transform of every section's distal end, shape (n, 4, 4)."""
    x = _checked_config(robot, config)
    out = np.empty((robot.n_sections, 4, 4))
    acc = np.eye(4)
    for i, length in enumerate(robot.lengths_mm()):
        acc = acc @ section_transform(x[2 * i], x[2 * i + 1], length)
        out[i] = acc
    return out


def forward_dq(robot: RobotModel, config: Sequence[float] | np.ndarray) -> np.ndarray:
    """Tip dual quaternion (8,) of a configuration, Eq. 8."""
    x = _checked_config(robot, config)
    return np.array([float(v) for v in chain_dq(list(x), robot.lengths_mm())])


def tip_pose(robot: RobotModel, config: Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tip position (mm) and orientation quaternion (w, x, y, z) of a configuration."""
    return dq_to_pose(forward_dq(robot, config))


def backbone_points(
    robot: RobotModel, config: Sequence[float] | np.ndarray, samples_per_section: int = 20
) -> np.ndarray:
    """Points along every arc, base frame, mm: shape (n, samples_per_section + 1, 3).

    Row i, column 0 is the base of section i and the last column its tip, so consecutive rows
    share an end point (each section can be drawn as its own line strip).
    """
    if samples_per_section < 1:
        raise InvalidConfigurationError(f"samples_per_section = {samples_per_section}, need at least 1")
    x = _checked_config(robot, config)
    pts = np.empty((robot.n_sections, samples_per_section + 1, 3))
    base = np.eye(4)
    for i, length in enumerate(robot.lengths_mm()):
        theta, phi = x[2 * i], x[2 * i + 1]
        for k in range(samples_per_section + 1):
            f = k / samples_per_section
            pts[i, k] = (base @ section_transform(theta * f, phi, length * f))[:3, 3]
        base = base @ section_transform(theta, phi, length)
    return pts
