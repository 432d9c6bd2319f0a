"""Shared fixtures: the shipped robot files and solvers built (or loaded from cache) once."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("RERUN_ANALYTICS", "off")

REPO = Path(__file__).resolve().parent.parent
ROBOTS = REPO / "robots"


@pytest.fixture(scope="session")
def robots_dir() -> Path:
    """The folder of shipped robot files."""
    return ROBOTS


@pytest.fixture(scope="session")
def paper_robot():
    """The paper's robot: 3 x 55 mm, 100 deg."""
    from pdqik.server.core.robot import load_robot

    return load_robot(ROBOTS / "paper3.toml")


@pytest.fixture()
def sessions():
    """(listening, connecting) Zenoh peer sessions on a free loopback port, closed after the test."""
    from loopback import connecting_session, free_port, listening_session

    port = free_port()
    server, client = listening_session(port), connecting_session(port)
    yield server, client
    client.close()
    server.close()
