"""A `pdq-router` child process: started on an endpoint, ready when it says so, killed and
restarted on the same endpoint (the benchmarks of faults through a router and the tests use it).
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

from pdqik.common.processes import die_with_parent, kill_child, stop_child, wait_while_running
from pdqik.proto.errors import ProtocolError
from pdqik.proto.router import READY_LINE

#: How long a router may take from its start to its ready line, s.
ROUTER_START_TIMEOUT_S = 30.0
_POLL_S = 0.005


class RouterStartError(ProtocolError):
    """A pdq-router child did not say it routes within its start timeout (its log is attached)."""


class RouterProcess:
    """``pdq-router --listen ENDPOINT [--zenoh-config FILE]`` as a child (context manager).

    Args:
        endpoint: Where it listens, e.g. "tcp/127.0.0.1:7447".
        log_path: Where its output goes (appended to over restarts).
        config_file: A Zenoh configuration file, or None.
        tied: The router gets SIGTERM when this process dies (pdq-server --workers).

    Attributes:
        proc: The current process.
        ready_ns: time.monotonic_ns() its current process printed its ready line (0 before).
        started_ns: time.monotonic_ns() its current process was started.
    """

    def __init__(
        self, endpoint: str, log_path: Path, config_file: Path | None = None, *, tied: bool = False
    ) -> None:
        self.endpoint, self.log_path, self._tied = endpoint, log_path, tied
        self._cmd = [sys.executable, "-m", "pdqik.proto.router", "--listen", endpoint]
        if config_file is not None:
            self._cmd += ["--zenoh-config", str(config_file)]
        self.ready_ns = self.started_ns = 0
        self.proc = self._spawn()

    def _spawn(self) -> subprocess.Popen:
        self._offset = self.log_path.stat().st_size if self.log_path.exists() else 0
        self.ready_ns, self.started_ns = 0, time.monotonic_ns()
        with open(self.log_path, "ab") as log:
            return subprocess.Popen(
                self._cmd,
                stdout=log,
                stderr=subprocess.STDOUT,
                preexec_fn=die_with_parent if self._tied else None,  # noqa: PLW1509 - one C call
            )

    def wait_ready(self, timeout_s: float = ROUTER_START_TIMEOUT_S) -> int:
        """Waits for the ready line of the current process; returns its time (monotonic ns).

        Raises:
            RouterStartError: it exited or did not say it routes within ``timeout_s``.
        """
        if not self.ready_ns:
            ready = wait_while_running(
                self.proc, lambda: READY_LINE in self.log()[self._offset :], timeout_s, _POLL_S
            )
            if not ready:
                raise RouterStartError(
                    f"pdq-router on {self.endpoint} did not say {READY_LINE!r} within {timeout_s:g} s "
                    f"(exit code {self.proc.poll()}): {self.log()[-1500:]}"
                )
            self.ready_ns = time.monotonic_ns()
        return self.ready_ns

    def kill(self) -> int:
        """SIGKILL (no goodbye to its sessions); returns time.monotonic_ns() of the kill."""
        return kill_child(self.proc)

    def restart(self) -> None:
        """Starts a new process on the same endpoint (after kill or stop)."""
        self.proc = self._spawn()

    def stop(self, timeout_s: float = 10.0) -> int:
        """SIGTERM (kill after ``timeout_s``); returns the exit code."""
        return stop_child(self.proc, timeout_s)

    def log(self) -> str:
        """What it printed so far (every process of it)."""
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    def __enter__(self) -> RouterProcess:
        return self

    def __exit__(self, *_exc) -> None:
        self.stop()
