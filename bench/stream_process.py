"""The stream client (stream_client.py) as a child process: started, ready and streaming when
it says so, killed, or stopped with its figures read back."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
from pathlib import Path

from pdqik.bench.errors import BenchError
from pdqik.bench.stream_client import READY_LINE, STREAMING_LINE
from pdqik.common.processes import kill_child, stop_child, wait_while_running

#: How long a stream client may take to open its session, and then to be streaming, s.
CLIENT_START_TIMEOUT_S = 60.0


class StreamProcess:
    """``python -m pdqik.bench.stream_client`` streaming at 1 kHz to ``endpoint``.

    Args:
        endpoint: The router's or the server's endpoint.
        folder: Where its log and figures go (``<name>.log``, ``<name>.json``).
        name: Its name in those files.
        extra: More flags (e.g. ["--mode", "peer"], ["--zenoh-config", FILE]).

    Attributes:
        started_ns: time.monotonic_ns() it was started.
        proc: The process.
    """

    def __init__(self, endpoint: str, folder: Path, name: str, extra: list[str] | None = None) -> None:
        self.name = name
        self.log_path, self.out_path = folder / f"{name}.log", folder / f"{name}.json"
        cmd = [sys.executable, "-m", "pdqik.bench.stream_client", "--connect", endpoint]
        self.started_ns = time.monotonic_ns()
        with open(self.log_path, "wb") as log:
            self.proc = subprocess.Popen(
                [*cmd, "--out", str(self.out_path), *(extra or [])], stdout=log, stderr=subprocess.STDOUT
            )

    def log(self) -> str:
        """What it printed so far."""
        return self.log_path.read_text(errors="replace")

    def _stamp(self, line: str, timeout_s: float) -> int:
        pattern = re.compile(re.escape(line) + r" (\d+)")
        found = wait_while_running(self.proc, lambda: pattern.search(self.log()), timeout_s, 0.005)
        if found is None:
            raise BenchError(f"stream client {self.name} did not say {line!r}: {self.log()[-2000:]}")
        return int(found.group(1))

    def wait_ready(self, timeout_s: float = CLIENT_START_TIMEOUT_S) -> int:
        """When its session was open (time.monotonic_ns(), its own stamp)."""
        return self._stamp(READY_LINE, timeout_s)

    def wait_streaming(self, timeout_s: float = CLIENT_START_TIMEOUT_S) -> int:
        """When it began the stream after its approach (time.monotonic_ns(), its own stamp)."""
        return self._stamp(STREAMING_LINE, timeout_s)

    def kill(self) -> int:
        """SIGKILL (no figures); returns time.monotonic_ns() of the kill."""
        return kill_child(self.proc)

    def stop(self, timeout_s: float = 20.0) -> dict:
        """SIGTERM, then its figures (stream_client.figures).

        Raises:
            BenchError: it wrote none.
        """
        stop_child(self.proc, timeout_s)
        if not self.out_path.exists():
            raise BenchError(f"stream client {self.name} wrote no figures: {self.log()[-2000:]}")
        return json.loads(self.out_path.read_text(encoding="utf-8"))
