"""The system tests' set-up: every compiled library a server process loads (the solver of each
robot the tests serve, the wire codec, the viewer's frame ring) is built here, once, before any
server starts, or found in the cache. A server child then only loads it, so no start-up timeout
of a test pays for a cold compile, which takes seconds on a quiet machine and many times that on
a loaded one."""

from __future__ import annotations

from pathlib import Path

import pytest

ROBOTS = Path(__file__).resolve().parents[2] / "robots"
#: The robot files the system tests and the benchmarks they run serve (pdq-loadtest's lt0, lt1,
#: ... are copies of paper3: the same geometry, the same library).
SERVED = ("paper3.toml", "uniform4.toml")


@pytest.fixture(scope="session", autouse=True)
def compiled_libraries() -> None:
    """Builds (or loads from the cache) what the servers of these tests load."""
    from pdqik.server.core.codegen import build_library
    from pdqik.server.core.robot import load_robot
    from pdqik.server.runtime.compiled_wire import build_wire_library
    from pdqik.server.viewer.frame_ring import ring_library

    for name in SERVED:
        build_library(load_robot(ROBOTS / name))
    build_wire_library()
    ring_library()
