"""A pdq-server child process for the benchmarks: a free loopback port (or a client of a router),
its token awaited, killed and restarted on demand, its stats read at the end, always stopped."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import zenoh

from pdqik.bench.errors import BenchError
from pdqik.common.processes import free_loopback_port, kill_child, stop_child, wait_while_running
from pdqik.proto.keys import RobotKeys
from pdqik.proto.transport import TransportOptions, open_from_options

STARTUP_TIMEOUT_S = 120.0
#: What pdq-server logs right after it declared a robot's liveliness token.
SERVING_LINE = "pdq-server INFO serving {robot_id} under"


class ServedRobot:
    """``pdq-server --robot ROBOT`` on a free port, or through a router (context manager).

    Args:
        robot: The robot file.
        robot_id: Its id.
        extra: More pdq-server flags.
        router: A router's endpoint: the server runs in client mode connected to it; None:
            it listens on a free loopback port of its own.

    Attributes:
        endpoint: Where clients connect (its own port, or the router).
        keys: The robot's keys.
        proc: The current server process.
    """

    def __init__(
        self, robot: Path, robot_id: str, extra: list[str] | None = None, router: str | None = None
    ) -> None:
        self._tmp = tempfile.TemporaryDirectory(prefix="pdq-bench-")
        folder = Path(self._tmp.name)
        self.endpoint = router or f"tcp/127.0.0.1:{free_loopback_port()}"
        self.keys = RobotKeys.for_robot(robot_id)
        self.stats_path, self.log_path = folder / "stats.json", folder / "server.log"
        where = ["--mode", "client", "--connect", router] if router else ["--listen", self.endpoint]
        cmd = [sys.executable, "-m", "pdqik.server.runtime.app", "--robot", str(robot), *where]
        self._cmd = [*cmd, "--log-every-s", "0", "--stats-json", str(self.stats_path), *(extra or [])]
        self._log = open(self.log_path, "wb")  # noqa: SIM115 - closed in stop()
        self._serving = SERVING_LINE.format(robot_id=robot_id)
        self.proc = self._spawn()
        self.stats: dict = {}
        self._stopped = False

    def _spawn(self) -> subprocess.Popen:
        self._log.flush()
        self._offset = self.log_path.stat().st_size
        return subprocess.Popen(self._cmd, stdout=self._log, stderr=subprocess.STDOUT)

    def kill(self) -> int:
        """SIGKILL (no goodbye, no stats); returns time.monotonic_ns() of the kill."""
        return kill_child(self.proc)

    def restart(self) -> None:
        """Starts a new server process with the same flags (after kill)."""
        self.proc = self._spawn()

    def wait_serving(self, timeout_s: float = STARTUP_TIMEOUT_S) -> int:
        """Waits until the current process logged that it serves (its token is declared);
        returns that moment, time.monotonic_ns() (polled every 5 ms).

        Raises:
            BenchError: it exited, or did not serve within ``timeout_s``.
        """
        if not wait_while_running(
            self.proc, lambda: self._serving in self.log()[self._offset :], timeout_s, 0.005
        ):
            raise BenchError(f"the server did not start serving: {self.log()[-2000:]}")
        return time.monotonic_ns()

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
