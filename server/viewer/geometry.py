"""What the viewer draws, for a whole batch of frames at once: backbones, section frames, cables.

kinematics.backbone_points evaluates one 4x4 product per sample point in Python: measured
here, 0.9 ms per frame for the paper's 3-section robot and 5.6 ms for 12 sections, so a
logger built on it could not keep up with a 1 kHz loop. These functions compute the same
PCC model (Eq. 1-3, R = Rz(phi) Ry(theta) Rz(-phi), sinc form at theta = 0) with numpy over
every frame, section and sample at once; tests/server/viewer/test_geometry.py checks them against
kinematics.backbone_points, kinematics.forward_transforms and tendons.cable_displacements_mm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pdqik.server.core.robot import RobotModel
from pdqik.server.core.tendons import bending_vectors, cable_matrix


def _sinc(x: np.ndarray) -> np.ndarray:
    """sin(x)/x, 1 at 0 (numpy's sinc is sin(pi x)/(pi x))."""
    return np.sinc(x / np.pi)


def _rotations(theta: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Rz(phi) Ry(theta) Rz(-phi) for arrays of angles (rad); shape (..., 3, 3)."""
    cp, sp, ct, st = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
    r = np.empty((*theta.shape, 3, 3))
    r[..., 0, 0] = cp * cp * ct + sp * sp
    r[..., 0, 1] = r[..., 1, 0] = cp * sp * (ct - 1.0)
    r[..., 0, 2] = cp * st
    r[..., 1, 1] = sp * sp * ct + cp * cp
    r[..., 1, 2] = sp * st
    r[..., 2, 0] = -cp * st
    r[..., 2, 1] = -sp * st
    r[..., 2, 2] = ct
    return r


def _arc_points(theta: np.ndarray, phi: np.ndarray, length_mm: np.ndarray) -> np.ndarray:
    """End point of arcs in their base frame, mm; broadcast shapes, result (..., 3)."""
    bend = 0.5 * theta * _sinc(0.5 * theta) ** 2
    return np.stack((np.cos(phi) * bend, np.sin(phi) * bend, _sinc(theta)), axis=-1) * length_mm[..., None]


@dataclass(frozen=True, slots=True)
class Geometry:
    """The drawn shape of a batch of F frames of one robot with n sections.

    Attributes:
        backbones_mm: Sample points along every section, (F, n, samples + 1, 3), mm; point 0
            of section i is the tip of section i - 1 (as kinematics.backbone_points).
        end_rotations: Base-frame rotation of every section's distal end, (F, n, 3, 3).
        end_positions_mm: Base-frame position of every section's distal end, (F, n, 3), mm.
    """

    backbones_mm: np.ndarray
    end_rotations: np.ndarray
    end_positions_mm: np.ndarray


def batch_geometry(lengths_mm: np.ndarray, config: np.ndarray, samples_per_section: int) -> Geometry:
    """Backbones and section end frames of F configurations.

    Args:
        lengths_mm: Section lengths, (n,), mm.
        config: (F, n, 2) of (theta, phi) per section, rad.
        samples_per_section: Segments per drawn arc, >= 1.
    """
    frames, n = config.shape[0], lengths_mm.shape[0]
    theta, phi = config[:, :n, 0], config[:, :n, 1]
    frac = np.arange(samples_per_section + 1) / samples_per_section
    local = _arc_points(
        theta[:, :, None] * frac, phi[:, :, None] + 0.0 * frac, lengths_mm[None, :, None] * frac
    )  # (F, n, P, 3)
    section_r = _rotations(theta, phi)  # (F, n, 3, 3)
    section_t = _arc_points(theta, phi, np.broadcast_to(lengths_mm, theta.shape))  # (F, n, 3)
    base_r = np.empty((frames, n, 3, 3))
    base_t = np.empty((frames, n, 3))
    end_r = np.empty((frames, n, 3, 3))
    end_t = np.empty((frames, n, 3))
    rot, pos = np.broadcast_to(np.eye(3), (frames, 3, 3)), np.zeros((frames, 3))
    for i in range(n):
        base_r[:, i], base_t[:, i] = rot, pos
        pos = pos + (rot @ section_t[:, i, :, None])[..., 0]
        rot = rot @ section_r[:, i]
        end_r[:, i], end_t[:, i] = rot, pos
    points = local @ np.swapaxes(base_r, -1, -2) + base_t[:, :, None, :]
    return Geometry(points, end_r, end_t)


class CableModel:
    """The tendon model of tendons.py (its matrix) over batches: every cable's displacement, mm.

    Args:
        robot: The robot and its tendon layout.
    """

    def __init__(self, robot: RobotModel) -> None:
        self._matrix_t = cable_matrix(robot).T  # (2n, cables)
        self.n_cables = self._matrix_t.shape[1]

    def displacements_mm(self, config: np.ndarray) -> np.ndarray:
        """(F, n_cables) displacements, mm, section by section, of (F, n, 2) configurations."""
        return bending_vectors(config.reshape(config.shape[0], -1)) @ self._matrix_t
