"""Shared fixtures: the shipped robot files and solvers built (or loaded from cache) once."""

from __future__ import annotations

import os
import sys
import threading
import time
from pathlib import Path

import pytest

os.environ.setdefault("RERUN_ANALYTICS", "off")

REPO = Path(__file__).resolve().parent.parent
ROBOTS = REPO / "robots"
#: How long threads the tests left running may take to end after the run, s.
LINGERING_THREADS_GRACE_S = 5.0
_EXIT_STATUS = pytest.StashKey[int]()


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    session.config.stash[_EXIT_STATUS] = int(exitstatus)


def pytest_unconfigure(config: pytest.Config) -> None:
    """A test that fails before it closes a Zenoh session leaves the session's callback thread
    (not a daemon) running, and Python would wait for it for ever at exit: the run would never
    end. Such threads are named, and the run exits without them, failed."""
    deadline = time.monotonic() + LINGERING_THREADS_GRACE_S
    for thread in _lingering():
        thread.join(max(0.0, deadline - time.monotonic()))
    left = _lingering()
    if left:
        names = ", ".join(t.name for t in left)
        sys.stdout.flush()
        sys.stderr.write(
            f"tests left {len(left)} thread(s) running after the run: {names}; exiting without them\n"
        )
        sys.stderr.flush()
        os._exit(config.stash.get(_EXIT_STATUS, 1) or 1)


def _lingering() -> list[threading.Thread]:
    main = threading.main_thread()
    return [t for t in threading.enumerate() if t is not main and not t.daemon and t.is_alive()]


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
