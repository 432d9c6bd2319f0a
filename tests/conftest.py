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


@pytest.fixture()
def delay_link():
    """A factory of DelayLinks (tests/support/link.py): ``delay_link(target_endpoint, delay_ms=10,
    jitter_ms=2, seed=1)`` forwards a free loopback port to the target; every link is closed after
    the test."""
    from pdqik.common.delay_link import DelayLink
    from pdqik.common.link_shape import LinkShape

    links: list[DelayLink] = []

    def make(target: str, **shape) -> DelayLink:
        link = DelayLink(target, LinkShape(**shape))
        links.append(link)
        return link

    yield make
    for link in links:
        link.close()
