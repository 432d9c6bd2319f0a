"""Child processes of our programs (a server started by the demo, the load test, a benchmark)."""

from __future__ import annotations

import signal
import subprocess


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
