"""A pdq-server child process on a free loopback port, for client-side tests."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

from pdqik.common.processes import stop_child
from pdqik.proto.transport import TransportOptions

from loopback import endpoint, free_port

REPO = Path(__file__).resolve().parents[2]
#: How long a server may take to start, s: imports and warm-up on a loaded machine (the solver
#: libraries are compiled before the system tests start: tests/system/conftest.py).
STARTUP_S = 90.0
#: A bound on an approach at the motion limits, s: under a second of real time on a quiet machine;
#: on a loaded one the answers come further apart and each moves the robot less, so it takes longer.
APPROACH_S = 60.0
#: Server flags for tests that check answers, not their timing: a deadline (10 s) and a maximum
#: target age (10 s) far beyond any stall of a working machine, so that no answer is
#: DEADLINE_MISSED or EXPIRED because the machine was loaded.
ANSWERS_NOT_TIMING = ("--deadline-us", "10000000", "--max-age-ms", "10000")


class ServerProcess:
    """Starts `python -m pdqik.server.runtime.app` serving the given robot files; always killed on close.

    With ``router`` (an endpoint) it runs in client mode connected to that router instead of
    listening on a port of its own; ``endpoint`` is then the router's. Otherwise the constructor
    returns once the server listens (wait_listening): a client-mode session opened before that
    fails after its own open timeout, however slowly the machine starts the server.
    """

    def __init__(
        self, tmp: Path, robots: list[str], *extra: str, port: int | None = None, router: str | None = None
    ) -> None:
        self.port = port or free_port()
        self.endpoint = router or endpoint(self.port)
        self.log_path = tmp / f"server-{self.port}.log"
        where = ["--mode", "client", "--connect", router] if router else ["--listen", self.endpoint]
        args = [
            sys.executable,
            "-m",
            "pdqik.server.runtime.app",
            *where,
            "--log-every-s",
            "0",
            *extra,
        ]
        for name in robots:
            args += ["--robot", str(REPO / "robots" / name)]
        self._log = open(self.log_path, "wb")  # noqa: SIM115 - closed in close()
        self.proc = subprocess.Popen(args, stdout=self._log, stderr=subprocess.STDOUT)
        if router is None:
            self.wait_listening()

    def wait_listening(self, timeout_s: float = STARTUP_S) -> None:
        """Waits until the server's log says its session listens on ``endpoint`` (bounded).

        Raises:
            AssertionError: the server exited first, or timeout_s passed (with its log).
        """
        line = f"Zenoh session listening on {self.endpoint}"
        deadline = time.monotonic() + timeout_s
        for _ in range(1_000_000):
            if line in self.log():
                return
            if self.proc.poll() is not None or time.monotonic() >= deadline:
                break
            time.sleep(0.02)
        raise AssertionError(
            f"pdq-server (exit code {self.proc.poll()}) did not listen on {self.endpoint} within "
            f"{timeout_s:g} s:\n{self.log()}"
        )

    def transport(self) -> TransportOptions:
        """Client-side Zenoh options that reach this server."""
        return TransportOptions(role="client", mode="client", connect=(self.endpoint,))

    def log(self) -> str:
        """What the server printed so far."""
        return self.log_path.read_text(errors="replace")

    def stop(self, timeout_s: float = 10.0) -> int:
        """SIGTERM, then kill after timeout_s; returns the exit code."""
        code = stop_child(self.proc, timeout_s)
        self._log.close()
        return code

    def __enter__(self) -> ServerProcess:
        return self

    def __exit__(self, *_exc) -> None:
        self.stop()
