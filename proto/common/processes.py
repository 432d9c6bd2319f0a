"""Child processes of our programs (a server started by the demo, the load test, a benchmark) and
the loopback ports they listen on."""

from __future__ import annotations

import ctypes
import ctypes.util
import signal
import socket
import subprocess
import time

#: prctl(2)'s option that signals a child when the thread that started it ends (Linux).
_PR_SET_PDEATHSIG = 1
# Looked up before any fork: the child only calls it.
_libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
_prctl = getattr(_libc, "prctl", None)


def free_loopback_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listened on a moment ago."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def stop_child(proc: subprocess.Popen, timeout_s: float = 10.0, sig: int = signal.SIGTERM) -> int:
    """Sends sig (default SIGTERM), waits up to timeout_s, then kills; returns the exit code.

    A child that already exited is only reaped.
    """
    if proc.poll() is None:
        proc.send_signal(sig)
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5.0)
    return proc.returncode


def kill_child(proc: subprocess.Popen) -> int:
    """SIGKILL (the child says no goodbye), reaped; returns time.monotonic_ns() of the kill."""
    killed = time.monotonic_ns()
    stop_child(proc, 5.0, signal.SIGKILL)
    return killed


def die_with_parent() -> None:
    """For ``Popen(preexec_fn=die_with_parent)``: the child gets SIGTERM when its parent dies,
    however it dies (SIGKILL included), so that no worker outlives its supervisor (Linux; a no-op
    where prctl is missing). It runs between fork and exec: one C call, nothing allocated."""
    if _prctl is not None:
        _prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
