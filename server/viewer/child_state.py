"""What a process started from the viewer's logger inherits from it, and what it must not.

The logger ignores SIGINT and SIGTERM (viewer_spec.logger_main), and an ignored signal stays
ignored across ``exec``: a native viewer or web viewer started as it is could be stopped by
neither Ctrl-C nor ``kill``. The logger also holds descriptors that multiprocessing made
inheritable in it (the pipe to the server, and the sentinel on which the server's
``Process.join`` waits): a viewer that inherits them keeps the sentinel open after the logger
has exited, and the server's join then waits for its whole timeout (measured: every close of a
spawn-mode viewer took the full 30-60 s). And a child that inherits stdout/stderr keeps the
server's pipes open (``pdq-server ... | tee log`` would not end while the viewer runs).

``started_child_state(log_path)`` puts all of that right for the processes started inside it.
Call it from the logger's main thread (signal handlers can only be set there).
"""

from __future__ import annotations

import contextlib
import os
import signal
from collections.abc import Iterator
from pathlib import Path

_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _open_descriptors() -> list[int]:
    try:
        return [int(fd) for fd in os.listdir("/proc/self/fd")]
    except OSError:  # no procfs: the usual low range
        return list(range(3, 256))


def close_on_exec_all() -> None:
    """Marks every descriptor above stderr non-inheritable (children get only 0, 1 and 2)."""
    for fd in _open_descriptors():
        if fd > 2:
            # closed meanwhile (the listing's own descriptor) or not a descriptor
            with contextlib.suppress(OSError):
                os.set_inheritable(fd, False)


@contextlib.contextmanager
def started_child_state(log_path: Path | None = None) -> Iterator[None]:
    """Inside: SIGINT/SIGTERM at their defaults and stdout/stderr on ``log_path`` (appended)
    when given, both restored on leaving; every descriptor above 2 is made non-inheritable
    for good (the logger starts nothing that needs one). Meanwhile Ctrl-C would end the
    logger (a window of the spawn call), and the output of the logger's own threads goes to
    the log too.

    Args:
        log_path: Where a started child's output goes; None = this process's stdout/stderr.
    """
    saved_handlers = {s: signal.signal(s, signal.SIG_DFL) for s in _SIGNALS}
    close_on_exec_all()
    saved_fds: tuple[int, int] | None = None
    try:
        if log_path is not None:
            log = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_APPEND | os.O_NOFOLLOW, 0o600)
            try:
                saved_fds = (os.dup(1), os.dup(2))
                os.dup2(log, 1)
                os.dup2(log, 2)
            finally:
                os.close(log)
        yield
    finally:
        if saved_fds is not None:
            os.dup2(saved_fds[0], 1)
            os.dup2(saved_fds[1], 2)
            for fd in saved_fds:
                os.close(fd)
        for s, handler in saved_handlers.items():
            signal.signal(s, handler)
