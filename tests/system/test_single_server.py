"""One server per robot, with two real server processes."""

from __future__ import annotations

import subprocess
import sys

import pytest

from pdqik.client.connection import ClientOptions, RobotClient
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus

from server_process import REPO, STARTUP_S, ServerProcess

pytestmark = pytest.mark.system

#: A one-shot solve is searched a few starts per tick: a bound far beyond its ticks, s.
SOLVE_TIMEOUT_S = 30.0


def _second_server(first: ServerProcess) -> subprocess.CompletedProcess:
    """A second pdq-server for paper3, connected to the first, run to its exit."""
    robot = str(REPO / "robots" / "paper3.toml")
    cmd = [sys.executable, "-m", "pdqik.server.runtime.app", "--robot", robot, "--listen", "tcp/127.0.0.1:0"]
    cmd += ["--connect", first.endpoint, "--log-every-s", "0"]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=STARTUP_S, check=False)


def test_a_second_server_for_a_served_robot_refuses_naming_the_robot_and_the_first(tmp_path):
    with (
        ServerProcess(tmp_path, ["paper3.toml"]) as first,
        RobotClient(ClientOptions("paper3", transport=first.transport())) as client,
    ):
        client.wait_for_server(STARTUP_S)
        info = client.info(timeout_s=SOLVE_TIMEOUT_S)
        second = _second_server(first)
        assert second.returncode == 1, second.stderr
        assert "robot 'paper3' is already served under pdq/paper3/*" in second.stderr
        assert f"server {info.server_id}" in second.stderr and f"pid {first.proc.pid}" in second.stderr
        # the first server serves on, untouched
        assert client.solve(Pose((5.0, 5.0, 160.0)), timeout_s=SOLVE_TIMEOUT_S).status == WireStatus.OK
        assert first.proc.poll() is None


def test_another_robot_beside_a_served_one_starts(tmp_path):
    with ServerProcess(tmp_path, ["paper3.toml"]) as first:
        with RobotClient(ClientOptions("paper3", transport=first.transport())) as client:
            client.wait_for_server(STARTUP_S)
        other = ServerProcess(tmp_path, ["uniform4.toml"], "--connect", first.endpoint)
        try:
            with RobotClient(ClientOptions("uniform4", transport=first.transport())) as client:
                client.wait_for_server(STARTUP_S)
                assert client.server_present
        finally:
            other.stop()
