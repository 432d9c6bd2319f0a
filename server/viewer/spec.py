"""The viewer's logger process as its parent sees it: what it is started with, its entry point
and its CPU priority, all free of Rerun imports.

The server's process imports this module (through viewer.py) but never Rerun: importing
rerun-sdk 0.41 alone starts three native threads (two tokio workers and a jemalloc
background thread) in the importing process, and the loop's process is to hold nothing
but the ring write. ``logger_main`` is what the spawned process runs; it imports the
logger (and Rerun) there.
"""

from __future__ import annotations

import os
import signal
from dataclasses import dataclass
from multiprocessing.connection import Connection

from pdqik.server.core.robot import RobotModel
from pdqik.server.viewer.options import ViewerOptions


@dataclass(frozen=True, slots=True)
class LoggerSpec:
    """What the logger process needs (pickled to it).

    Attributes:
        ring_name: The shared-memory frame ring to attach to.
        robots: The robots, in the order of the frames' ``robot`` index.
        options: Viewer settings.
        recording_id: Rerun recording id; None = a fresh one.
    """

    ring_name: str
    robots: tuple[RobotModel, ...]
    options: ViewerOptions
    recording_id: str | None = None


LOW_NICE = 19


def _threads(pid: int | str = "self") -> list[int]:
    """Thread ids of process ``pid`` (Linux applies a priority per thread); for this process
    [0] (the caller) when /proc cannot tell, else [] (the process is gone)."""
    try:
        return [int(tid) for tid in os.listdir(f"/proc/{pid}/task")]
    except OSError:
        return [0] if pid == "self" else []


def lower_priority(priority: str) -> None:
    """Lowers this process's CPU priority as ``priority`` asks (ViewerOptions.logger_priority).

    Applied to every thread the process already has (Rerun's native threads, and whatever
    the spawn start-up started); the threads started later inherit the policy. Whatever is
    refused leaves the priority as it was; the server reports what the logger runs with
    (Viewer.stats, ``logger_priority``).
    """
    if priority == "idle":
        try:
            for tid in _threads():
                os.sched_setscheduler(tid, os.SCHED_IDLE, os.sched_param(0))
            return
        except (AttributeError, OSError):
            priority = "low"  # e.g. a kernel or container without SCHED_IDLE
    if priority == "low":
        try:
            for tid in _threads():
                os.setpriority(os.PRIO_PROCESS, tid, LOW_NICE)
        except OSError:
            pass


def restore_priority(pid: int) -> bool:
    """Gives every thread of process ``pid`` normal priority back (SCHED_OTHER, nice 0).

    Called by the server on the logger once the loop has ended: the recording then comes first,
    and a logger left at SCHED_IDLE beside a CPU hog would not finish it within the close
    timeout. Raising a priority needs CAP_SYS_NICE (or RLIMIT_NICE); without it the priority
    stays lowered and the close is bounded by its timeout. Returns True when every thread runs
    at normal priority afterwards.
    """
    restored = True
    for tid in _threads(pid):
        try:
            if os.sched_getscheduler(tid) == os.SCHED_IDLE:
                os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
            if os.getpriority(os.PRIO_PROCESS, tid) > 0:
                os.setpriority(os.PRIO_PROCESS, tid, 0)
        except ProcessLookupError:
            continue  # the thread has ended
        except (AttributeError, OSError):
            restored = False
    return restored


def describe_priority(pid: int) -> str:
    """The CPU priority process ``pid`` runs with: "SCHED_IDLE", "nice 19", ... or "unknown"."""
    try:
        if os.sched_getscheduler(pid) == os.SCHED_IDLE:
            return "SCHED_IDLE"
        return f"nice {os.getpriority(os.PRIO_PROCESS, pid)}"
    except (AttributeError, OSError):
        return "unknown"


def logger_main(spec: LoggerSpec, conn: Connection, stop) -> None:
    """Entry point of the spawned logger process (multiprocessing target).

    SIGINT and SIGTERM are ignored here: Ctrl-C in a terminal (and a service manager
    stopping the whole process group) signals the logger together with the server, and a
    logger that died on it would leave the recording without its last batches. The
    server stops it through ``stop`` after the loop has ended, and the logger also ends
    on its own once the server's process is gone. Its CPU priority is lowered
    (``lower_priority``) once its sinks are open, before it reports ready and takes frames: the
    loop and its clients come before the recording. Not before: at SCHED_IDLE, beside any busy
    process of normal priority (a CPU hog, another server), the import of Rerun never got the CPU
    and the viewer never started; the server is not serving yet while it waits for ready. So the
    viewers started with the sinks (the web viewer of "serve", the native viewer of "spawn")
    keep normal priority.

    Args:
        spec: What to record and where.
        conn: Sends ("ready", endpoints) / ("error", text), then ("closed", counts).
        stop: A multiprocessing Event the server sets to end the recording.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    from pdqik.server.viewer.logger import run_logger  # imports rerun: only ever in this process

    run_logger(spec, conn, stop)
