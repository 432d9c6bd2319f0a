"""A pdq-server child process for the attack and fuzz benchmarks: a free loopback port, its
token awaited, its stats read at the end, always stopped."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import zenoh

from pdqik.bench.errors import BenchError
from pdqik.common.processes import free_loopback_port, stop_child
from pdqik.proto.keys import RobotKeys
from pdqik.proto.transport import TransportOptions, open_from_options

STARTUP_TIMEOUT_S = 120.0


class ServedRobot:
    """``pdq-server --robot ROBOT`` on a free port (context manager).

    Args:
        robot: The robot file.
        robot_id: Its id.
        extra: More pdq-server flags.

    Attributes:
        endpoint: Where it listens.
        keys: The robot's keys.
        proc: The server process.
    """

    def __init__(self, robot: Path, robot_id: str, extra: list[str] | None = None) -> None:
        self._tmp = tempfile.TemporaryDirectory(prefix="pdq-bench-")
        folder = Path(self._tmp.name)
        self.endpoint = f"tcp/127.0.0.1:{free_loopback_port()}"
        self.keys = RobotKeys.for_robot(robot_id)
        self.stats_path, self.log_path = folder / "stats.json", folder / "server.log"
        cmd = [sys.executable, "-m", "pdqik.server.runtime.app", "--robot", str(robot)]
        cmd += ["--listen", self.endpoint, "--log-every-s", "0", "--stats-json", str(self.stats_path)]
        self._log = open(self.log_path, "wb")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen([*cmd, *(extra or [])], stdout=self._log, stderr=subprocess.STDOUT)
        self.stats: dict = {}
        self._stopped = False

    def session(self) -> zenoh.Session:
        """A new client-mode session connected to the server (close it)."""
        return open_from_options(TransportOptions(role="client", mode="client", connect=(self.endpoint,)))

    def wait_alive(self, session: zenoh.Session) -> None:
        """Waits for the server's token; raises BenchError when it does not come."""
        alive = session.liveliness().declare_subscriber(
            self.keys.alive, zenoh.handlers.FifoChannel(16), history=True
        )
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        while time.monotonic() < deadline and self.proc.poll() is None:
            if alive.try_recv() is not None:
                alive.undeclare()
                return
            time.sleep(0.02)
        raise BenchError(f"the server did not declare {self.keys.alive}: {self.log()[-2000:]}")

    def log(self) -> str:
        """What the server printed."""
        return self.log_path.read_text(errors="replace")

    def stop(self) -> dict:
        """SIGTERM (kill after 10 s); returns the server's whole-run stats ({} if none)."""
        if self._stopped:
            return self.stats
        self._stopped = True
        stop_child(self.proc, 10.0)
        self._log.close()
        if self.stats_path.exists():
            self.stats = json.loads(self.stats_path.read_text())
        self._tmp.cleanup()
        return self.stats

    def __enter__(self) -> ServedRobot:
        return self

    def __exit__(self, *_exc) -> None:
        self.stop()
