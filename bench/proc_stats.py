"""What a process holds, from /proc: resident memory, open file descriptors, threads (Linux)."""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from pathlib import Path

from pdqik.bench.errors import BenchError

PROC = Path("/proc")


@dataclass(frozen=True, slots=True)
class ProcessSample:
    """One look at a process.

    Attributes:
        rss_kb: Resident set size (VmRSS), KiB.
        fds: Open file descriptors (entries of /proc/<pid>/fd).
        threads: Threads (entries of /proc/<pid>/task).
    """

    rss_kb: int
    fds: int
    threads: int

    def as_dict(self) -> dict:
        """Its fields, and the RSS in MB."""
        return {**asdict(self), "rss_mb": self.rss_kb / 1024.0}


def sample(pid: int) -> ProcessSample:
    """The process's RSS, descriptors and threads now.

    Raises:
        BenchError: no such process, or /proc does not tell (not Linux).
    """
    base = PROC / str(pid)
    try:
        status = (base / "status").read_text(encoding="utf-8")
        fds = len(os.listdir(base / "fd"))
        threads = len(os.listdir(base / "task"))
    except OSError as exc:
        raise BenchError(f"cannot read /proc/{pid} ({exc}); is the process alive, on Linux?") from None
    fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
    rss = fields.get("VmRSS", "").split()
    if not rss:
        raise BenchError(f"/proc/{pid}/status has no VmRSS (a zombie?)")
    return ProcessSample(int(rss[0]), fds, threads)
