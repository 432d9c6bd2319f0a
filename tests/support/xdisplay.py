"""A virtual X display (Xvfb) for tests that start the native Rerun viewer.

The viewer renders with wgpu; under Xvfb it uses Mesa's software Vulkan driver (lavapipe,
Debian's mesa-vulkan-drivers). ``ensure_xvfb`` installs both with apt-get when Xvfb is
missing, as devtools.ensure_chromium does for the browser test.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

from pdqik.common.processes import stop_child

PACKAGES = ("xvfb", "mesa-vulkan-drivers")
INSTALL_TIMEOUT_S = 900.0
START_TIMEOUT_S = 15.0


class XvfbUnavailable(RuntimeError):
    """Xvfb is missing and could not be installed, or did not start."""


def ensure_xvfb() -> str:
    """Xvfb's path; installs PACKAGES with apt-get when it is missing.

    Raises:
        XvfbUnavailable: apt-get is missing or fails, or no Xvfb is on PATH afterwards.
    """
    path = shutil.which("Xvfb")
    if path:
        return path
    if shutil.which("apt-get") is None:
        raise XvfbUnavailable(f"Xvfb is not installed and apt-get is missing: install {' '.join(PACKAGES)}")
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    for cmd in (["apt-get", "update", "-qq"], ["apt-get", "install", "-y", "-qq", *PACKAGES]):
        done = subprocess.run(
            cmd, env=env, capture_output=True, text=True, timeout=INSTALL_TIMEOUT_S, check=False
        )
        if done.returncode != 0:
            raise XvfbUnavailable(
                f"{' '.join(cmd)} failed ({done.returncode}): {(done.stderr or done.stdout)[-1500:]}"
            )
    path = shutil.which("Xvfb")
    if not path:
        raise XvfbUnavailable(f"apt-get install {' '.join(PACKAGES)} left no Xvfb on PATH")
    return path


def _free_display() -> int:
    for n in range(90, 190):
        if not Path(f"/tmp/.X11-unix/X{n}").exists() and not Path(f"/tmp/.X{n}-lock").exists():
            return n
    raise XvfbUnavailable("no free X display number in :90..:189")


@contextlib.contextmanager
def virtual_display() -> Iterator[str]:
    """Runs Xvfb (no TCP listener) for the block; yields its DISPLAY value, e.g. ":90"."""
    n = _free_display()
    proc = subprocess.Popen(
        [ensure_xvfb(), f":{n}", "-screen", "0", "1280x800x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        socket_path = Path(f"/tmp/.X11-unix/X{n}")
        deadline = time.monotonic() + START_TIMEOUT_S
        while not socket_path.exists():
            if proc.poll() is not None or time.monotonic() > deadline:
                raise XvfbUnavailable(
                    f"Xvfb :{n} did not start within {START_TIMEOUT_S:g} s (exit code {proc.poll()})"
                )
            time.sleep(0.05)
        yield f":{n}"
    finally:
        stop_child(proc, timeout_s=5.0)
