"""Child processes of our programs (a server started by the demo, the load test, a benchmark) and
the loopback ports they listen on."""

from __future__ import annotations

import ctypes
import ctypes.util
import random
import signal
import socket
import subprocess
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar, cast

from pdqik.common.polling import wait_for

#: Where the kernel takes the local port of a socket that connects (or binds port 0) from.
EPHEMERAL_RANGE_FILE = Path("/proc/sys/net/ipv4/ip_local_port_range")
#: Linux's default of that range, when the file cannot be read.
DEFAULT_EPHEMERAL_RANGE = (32768, 60999)
#: The lowest port free_loopback_port hands out (above the well-known and most registered services).
LOWEST_PORT = 10000
#: Ports tried at random before free_loopback_port falls back to one the kernel picks.
PORT_ATTEMPTS = 200
#: How long a SIGKILLed child may take to be reaped, s: at once on a quiet machine, but a process
#: with many threads on a loaded core took over 5 s (once, in a suite run pinned to one core).
REAP_TIMEOUT_S = 30.0
#: What wait_while_running's poll returns when the child has exited.
_EXITED = object()
T = TypeVar("T")
_random = random.SystemRandom()  # forked children must not share one sequence of ports

#: prctl(2)'s option that signals a child when the thread that started it ends (Linux).
_PR_SET_PDEATHSIG = 1
# Looked up before any fork: the child only calls it.
_libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
_prctl = getattr(_libc, "prctl", None)


def free_loopback_port() -> int:
    """A TCP port on 127.0.0.1 that nothing used a moment ago, outside the kernel's ephemeral range.

    The port is free when this returns, not reserved: whoever listens on it binds it a little
    later. A port the kernel picks (bind to port 0) comes from the ephemeral range, from which
    every socket that connects anywhere on the machine takes its local port too: on a busy
    machine one of them could take it in between, and the listen fails "address in use". A
    port below that range (or above it) is taken only by a program that asks for it by number.
    """
    low, high = _port_range()
    for _ in range(PORT_ATTEMPTS if low <= high else 0):
        port = _random.randint(low, high)
        with socket.socket() as sock:
            try:
                sock.bind(("127.0.0.1", port))
            except OSError:  # in use (or in TIME_WAIT): try another
                continue
            return port
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _port_range() -> tuple[int, int]:
    """The ports free_loopback_port draws from: below the ephemeral range, else above it."""
    try:
        first, last = (int(v) for v in EPHEMERAL_RANGE_FILE.read_text().split())
    except (OSError, ValueError):
        first, last = DEFAULT_EPHEMERAL_RANGE
    if first - 1 - LOWEST_PORT >= 1000:
        return LOWEST_PORT, first - 1
    return last + 1, 65535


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
            proc.wait(timeout=REAP_TIMEOUT_S)
    return proc.returncode


def wait_while_running(
    proc: subprocess.Popen, probe: Callable[[], T], timeout_s: float, interval_s: float
) -> T | None:
    """``probe``'s first truthy value (a line in the child's log, say), polled with ``wait_for``
    while the child runs; None when the child exited first or ``timeout_s`` passed."""
    value = wait_for(lambda: probe() or (proc.poll() is not None and _EXITED), timeout_s, interval_s)
    return None if value is _EXITED else cast("T", value)


def kill_child(proc: subprocess.Popen) -> int:
    """SIGKILL (the child says no goodbye), reaped; returns time.monotonic_ns() of the kill."""
    killed = time.monotonic_ns()
    stop_child(proc, REAP_TIMEOUT_S, signal.SIGKILL)
    return killed


def die_with_parent() -> None:
    """For ``Popen(preexec_fn=die_with_parent)``: the child gets SIGTERM when its parent dies,
    however it dies (SIGKILL included), so that no worker outlives its supervisor (Linux; a no-op
    where prctl is missing). It runs between fork and exec: one C call, nothing allocated."""
    if _prctl is not None:
        _prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
