"""The viewer's sinks where the pipeline tests do not reach: a spawned native viewer."""

from __future__ import annotations

import os
import signal
import socket
import time
from pathlib import Path

import pytest

from pdqik.server.core.robot import uniform_robot
from pdqik.server.viewer.errors import ViewerError
from pdqik.server.viewer.frame_ring import Frame
from pdqik.server.viewer.options import ViewerOptions
from pdqik.server.viewer.viewer import Viewer

from loopback import free_port, wait_for
from xdisplay import XvfbUnavailable, ensure_xvfb, virtual_display


def test_spawn_without_a_display_fails_start_and_says_what_to_use_instead(monkeypatch):
    for name in ("DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(name, raising=False)
    options = ViewerOptions(mode="spawn", grpc_port=free_port(), startup_timeout_s=60.0)
    with pytest.raises(ViewerError, match=r"not listening.*no display.*--rerun serve"):
        Viewer.start([uniform_robot(2)], options)


def _viewer_pids(port: int) -> list[int]:
    """Processes of the rerun binary started with --port=PORT."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                args = (entry / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if args and args[0].endswith(b"/rerun") and f"--port={port}".encode() in args:
                pids.append(int(entry.name))
    return pids


def _exited(pid: int) -> bool:
    """True when the process is gone or a zombie."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] == "Z"
    except OSError:
        return True


def _gone(pid: int, timeout_s: float) -> bool:
    return wait_for(lambda: _exited(pid), timeout_s, 0.05) is not None


def test_a_spawned_viewer_gets_every_frame_closes_at_once_and_stops_on_sigterm(monkeypatch):
    try:
        ensure_xvfb()
    except XvfbUnavailable as exc:
        pytest.fail(f"the spawn test needs Xvfb and Mesa's Vulkan driver: {exc}")
    robot, port = uniform_robot(2), free_port()
    pose = (20.0, 0.0, 130.0, 1.0, 0.0, 0.0, 0.0)
    with virtual_display() as display:
        monkeypatch.setenv("DISPLAY", display)
        monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
        viewer = Viewer.start([robot], ViewerOptions(mode="spawn", grpc_port=port))
        pids = _viewer_pids(port)
        try:
            assert len(pids) == 1, pids
            for i in range(500):
                viewer.record(
                    0,
                    Frame(
                        i + 1,
                        i,
                        time.monotonic_ns(),
                        0,
                        False,
                        5.0,
                        30.0,
                        0.0,
                        0.0,
                        [0.5, 0.1] * robot.n_sections,
                        pose,
                        pose,
                        None,
                    ),
                )
            t0 = time.monotonic()
            stats = viewer.close(timeout_s=30.0)
            closing_s = time.monotonic() - t0
            # The viewer outlives the server, but holds none of the logger's descriptors: the
            # close does not wait for it (before the fix every close took its whole timeout).
            assert closing_s < 10.0 and stats["error"] is None
            assert stats["frames_recorded"] == 500 and stats["frames_dropped"] == 0
            assert Path(stats["endpoints"]["viewer_log"]).is_file()
            with socket.create_connection(("127.0.0.1", port), timeout=5.0):
                pass  # still listening for another recording
            os.kill(pids[0], signal.SIGTERM)  # not ignored, as the logger's SIGTERM is
            assert _gone(pids[0], 15.0)
        finally:
            for pid in _viewer_pids(port):
                os.kill(pid, signal.SIGKILL)
