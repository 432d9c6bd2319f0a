"""The viewer's sinks where the pipeline tests do not reach: a spawned native viewer."""

from __future__ import annotations

import pytest

from loopback import free_port
from pdqik.server.robot import uniform_robot
from pdqik.server.viewer import Viewer
from pdqik.server.viewer_errors import ViewerError
from pdqik.server.viewer_options import ViewerOptions


def test_spawn_without_a_display_fails_start_and_says_what_to_use_instead(monkeypatch):
    for name in ("DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(name, raising=False)
    options = ViewerOptions(mode="spawn", grpc_port=free_port(), startup_timeout_s=60.0)
    with pytest.raises(ViewerError, match=r"not listening.*no display.*--rerun serve"):
        Viewer.start([uniform_robot(2)], options)
