"""The viewer's batched geometry equals the reference kinematics and tendon model."""

from __future__ import annotations

import numpy as np
import pytest

from pdqik.server.core.kinematics import backbone_points, forward_transforms
from pdqik.server.core.robot import uniform_robot
from pdqik.server.core.tendons import cable_displacements_mm
from pdqik.server.viewer.geometry import CableModel, batch_geometry


def _configs(n: int, frames: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    cfg = np.stack([rng.uniform(-1.7, 1.7, (frames, n)), rng.uniform(-np.pi, np.pi, (frames, n))], axis=-1)
    cfg[0, :, 0] = 0.0  # straight
    cfg[1, 0, 0] = 1e-9  # the series branch of sinc
    return cfg


@pytest.mark.parametrize("n", [1, 3, 12])
def test_backbones_and_end_frames_match_kinematics(n):
    robot = uniform_robot(n, length_mm=40.0 + n)
    cfg = _configs(n, 6, seed=n)
    geo = batch_geometry(np.array(robot.lengths_mm()), cfg, 10)
    assert geo.backbones_mm.shape == (6, n, 11, 3)
    for f in range(6):
        flat = cfg[f].reshape(-1)
        np.testing.assert_allclose(geo.backbones_mm[f], backbone_points(robot, flat, 10), atol=1e-9)
        ends = forward_transforms(robot, flat)
        np.testing.assert_allclose(geo.end_rotations[f], ends[:, :3, :3], atol=1e-12)
        np.testing.assert_allclose(geo.end_positions_mm[f], ends[:, :3, 3], atol=1e-9)


def test_config_wider_than_the_robot_reads_only_its_sections():
    robot = uniform_robot(2)
    cfg = np.concatenate((_configs(2, 3, 7), np.full((3, 4, 2), np.nan)), axis=1)
    geo = batch_geometry(np.array(robot.lengths_mm()), cfg, 4)
    assert np.isfinite(geo.backbones_mm).all()


def test_cable_displacements_match_tendons():
    robot = uniform_robot(4, cables=4)
    model = CableModel(robot)
    cfg = _configs(4, 5, seed=3)
    got = model.displacements_mm(cfg)
    assert got.shape == (5, 16)
    for f in range(5):
        want = np.concatenate([np.array(row) for row in cable_displacements_mm(robot, cfg[f].reshape(-1))])
        np.testing.assert_allclose(got[f], want, atol=1e-12)
