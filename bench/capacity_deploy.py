"""The served side of a `pdq-bench capacity` step: N robots in one of the two layouts, on loopback.

* ``single``: one pdq-server serving every robot in one process, listening on a free loopback
  port (the generator connects to it);
* ``workers``: ``pdq-server --workers K``, which starts a pdq-router on that port and K worker
  processes behind it (workers.py, supervisor.py), K = one per robot unless told otherwise.

Each step starts its deployment afresh (its counters then cover the step and its priming only)
and stops it with SIGTERM, reading its --stats-json. The CPU time of every process of the
deployment (the server, or the supervisor, the router and each worker) is read from /proc at
the step's start and end, so that the figures cover the measured run and nothing else.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from pdqik.bench.errors import BenchError
from pdqik.bench.proc_stats import command_line, cpu_seconds, descendants
from pdqik.common.processes import free_loopback_port, stop_child

LAYOUTS = ("single", "workers")
#: --workers of the workers layout: one worker per robot.
PER_ROBOT = "robots"
STOP_TIMEOUT_S = 20.0


class Deployment:
    """A deployment of ``robot_files`` in ``layout`` (context manager: always stopped).

    Args:
        layout: "single" or "workers".
        robot_files: One robot each, files named after their ids (``lt0.toml``).
        folder: Where its log and stats go.
        workers: For "workers": PER_ROBOT, "auto" or a count.
        extra: More pdq-server flags (every process of the deployment gets them).

    Attributes:
        endpoint: Where the generator connects.
        proc: The server (single) or the supervisor (workers).
    """

    def __init__(
        self,
        layout: str,
        robot_files: list[Path],
        folder: Path,
        *,
        workers: str = PER_ROBOT,
        extra: list[str] | None = None,
    ) -> None:
        if layout not in LAYOUTS:
            raise BenchError(f"layout {layout!r} is not one of {', '.join(LAYOUTS)}")
        self.layout = layout
        self.endpoint = f"tcp/127.0.0.1:{free_loopback_port()}"
        self.stats_path = folder / f"{layout}-{len(robot_files)}-stats.json"
        self.log_path = folder / f"{layout}-{len(robot_files)}.log"
        cmd = [sys.executable, "-m", "pdqik.server.runtime.app", "--listen", self.endpoint]
        cmd += ["--stats-json", str(self.stats_path), "--log-every-s", "0"]
        for path in robot_files:
            cmd += ["--robot", str(path)]
        if layout == "workers":
            cmd += ["--workers", str(len(robot_files)) if workers == PER_ROBOT else workers]
        self.command = [*cmd, *(extra or [])]
        self._log = open(self.log_path, "wb")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(self.command, stdout=self._log, stderr=subprocess.STDOUT)
        self.exit_code: int | None = None
        self.stats: dict = {}

    def running(self) -> bool:
        """True while its first process runs."""
        return self.proc.poll() is None

    def processes(self) -> dict[str, int]:
        """Its processes now, by role: "server", or "supervisor", "router" and "worker (ids)"."""
        if self.layout == "single":
            return {"server": self.proc.pid}
        found = {"supervisor": self.proc.pid}
        for pid in descendants(self.proc.pid):
            words = command_line(pid)
            if "pdqik.proto.router" in words:
                found["router"] = pid
            elif "pdqik.server.runtime.app" in words:
                ids = [Path(w.split("=", 1)[1]).stem for w in words if w.startswith("--robot=")]
                found[f"worker ({', '.join(ids)})"] = pid
        return found

    @staticmethod
    def cpu(processes: dict[str, int]) -> dict[str, float | None]:
        """CPU time of each process so far, s (None for one that ended)."""
        out: dict[str, float | None] = {}
        for role, pid in processes.items():
            try:
                out[role] = cpu_seconds(pid)
            except BenchError:
                out[role] = None
        return out

    def log(self) -> str:
        """What it printed."""
        return self.log_path.read_text(errors="replace")

    def stop(self) -> dict:
        """SIGTERM (killed after STOP_TIMEOUT_S); its --stats-json ({} when it wrote none)."""
        if self.exit_code is None:
            self.exit_code = stop_child(self.proc, STOP_TIMEOUT_S)
            self._log.close()
            if self.stats_path.exists():
                self.stats = json.loads(self.stats_path.read_text(encoding="utf-8"))
        return self.stats

    def __enter__(self) -> Deployment:
        return self

    def __exit__(self, *_exc) -> None:
        self.stop()
