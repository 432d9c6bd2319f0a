"""What a process started inside started_child_state inherits: default signals, stdin/out/err
only, and its output in the log file."""

from __future__ import annotations

import os
import signal
import subprocess

from pdqik.server.viewer.child_state import started_child_state


def test_a_child_gets_default_signals_no_extra_descriptors_and_writes_to_the_log(tmp_path):
    r, w = os.pipe()
    os.set_inheritable(w, True)  # as multiprocessing leaves its pipes in a spawned process
    previous = {s: signal.signal(s, signal.SIG_IGN) for s in (signal.SIGINT, signal.SIGTERM)}
    log = tmp_path / "child.log"
    try:
        with started_child_state(log):
            subprocess.run(
                ["sh", "-c", "grep SigIgn /proc/self/status; ls /proc/self/fd"],
                close_fds=False,
                timeout=10,
                check=True,
            )
        assert signal.getsignal(signal.SIGTERM) == signal.SIG_IGN  # restored for the logger
        assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN
        subprocess.run(["sh", "-c", "echo after"], timeout=10, check=True)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        os.close(r)
        os.close(w)
    text = log.read_text()
    ignored = int(text.split("SigIgn:")[1].split()[0], 16)
    assert not ignored & (1 << (signal.SIGTERM - 1)) and not ignored & (1 << (signal.SIGINT - 1))
    descriptors = {int(x) for x in text.split("\n", 1)[1].split()}
    assert descriptors <= {0, 1, 2, 3}  # 3: the directory ls itself opened
    assert "after" not in text  # stdout is back on the test's own
