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


#: Clock ticks per second of /proc's CPU times.
CLOCK_TICKS_S = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def _stat_fields(pid: int) -> list[str]:
    """The fields of /proc/<pid>/stat after the command name (field 3, the state, first)."""
    try:
        text = (PROC / str(pid) / "stat").read_text(encoding="utf-8")
    except OSError as exc:
        raise BenchError(f"cannot read /proc/{pid}/stat ({exc}); is the process alive, on Linux?") from None
    return text[text.rindex(")") + 2 :].split()


def cpu_seconds(pid: int) -> float:
    """CPU time the process has used so far, every thread, user and system, s (a 10 ms tick).

    Raises:
        BenchError: no such process, or no /proc.
    """
    fields = _stat_fields(pid)
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS_S  # utime, stime: fields 14, 15


def descendants(pid: int) -> list[int]:
    """The process's children, their children and so on, now (from every /proc/<n>/stat)."""
    parent_of: dict[int, int] = {}
    for entry in PROC.iterdir():
        if entry.name.isdigit():
            try:
                parent_of[int(entry.name)] = int(_stat_fields(int(entry.name))[1])
            except (BenchError, IndexError, ValueError):
                continue  # ended meanwhile
    found, frontier = [], [pid]
    while frontier:
        children = [child for child, parent in parent_of.items() if parent in frontier]
        found += children
        frontier = children
    return sorted(found)


def command_line(pid: int) -> list[str]:
    """The process's command line ([] once it ended)."""
    try:
        raw = (PROC / str(pid) / "cmdline").read_bytes()
    except OSError:
        return []
    return [part.decode(errors="replace") for part in raw.split(b"\0") if part]


@dataclass(frozen=True, slots=True)
class MachineCpu:
    """The machine's CPU time so far, over all CPUs (/proc/stat), s.

    Attributes:
        busy_s: Running anything (user, nice, system, interrupts).
        idle_s: Idle or waiting for I/O.
        steal_s: Taken by the hypervisor for other guests.
    """

    busy_s: float
    idle_s: float
    steal_s: float

    def minus(self, before: MachineCpu) -> MachineCpu:
        """The CPU time between ``before`` and this one."""
        return MachineCpu(
            self.busy_s - before.busy_s, self.idle_s - before.idle_s, self.steal_s - before.steal_s
        )


def machine_cpu() -> MachineCpu:
    """The machine's CPU time so far.

    Raises:
        BenchError: no /proc/stat.
    """
    try:
        first = (PROC / "stat").read_text(encoding="utf-8").splitlines()[0].split()
    except OSError as exc:
        raise BenchError(f"cannot read /proc/stat ({exc}); on Linux only") from None
    user, nice, system, idle, iowait, irq, softirq, steal = (int(v) / CLOCK_TICKS_S for v in first[1:9])
    return MachineCpu(user + nice + system + irq + softirq, idle + iowait, steal)
