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

from debian import LOCK_WAIT

from pdqik.common.processes import stop_child

PACKAGES = ("xvfb", "mesa-vulkan-drivers")
INSTALL_TIMEOUT_S = 900.0
START_TIMEOUT_S = 60.0  # its start on a loaded machine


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
    apt = ["apt-get", *LOCK_WAIT]
    for cmd in ([*apt, "update", "-qq"], [*apt, "install", "-y", "-qq", *PACKAGES]):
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


@contextlib.contextmanager
def virtual_display() -> Iterator[str]:
    """Runs Xvfb (no TCP listener) for the block; yields its DISPLAY value, e.g. ":90".

    Xvfb picks a free display number itself and writes it to a pipe (-displayfd): two test runs
    starting a display at the same moment on one machine never take the same number.
    """
    read_fd, write_fd = os.pipe()
    proc = subprocess.Popen(
        [ensure_xvfb(), "-displayfd", str(write_fd), "-screen", "0", "1280x800x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        pass_fds=(write_fd,),
    )
    os.close(write_fd)
    try:
        number = _read_display(read_fd, proc)
        socket_path = Path(f"/tmp/.X11-unix/X{number}")
        deadline = time.monotonic() + START_TIMEOUT_S
        while not socket_path.exists():
            if proc.poll() is not None or time.monotonic() > deadline:
                raise XvfbUnavailable(
                    f"Xvfb :{number} did not start within {START_TIMEOUT_S:g} s (exit code {proc.poll()})"
                )
            time.sleep(0.05)
        yield f":{number}"
    finally:
        os.close(read_fd)
        stop_child(proc, timeout_s=5.0)


def _read_display(read_fd: int, proc: subprocess.Popen) -> int:
    """The display number Xvfb writes to its -displayfd pipe (a line), within START_TIMEOUT_S."""
    import select

    text, deadline = b"", time.monotonic() + START_TIMEOUT_S
    while not text.endswith(b"\n"):
        left = deadline - time.monotonic()
        ready, _, _ = select.select([read_fd], [], [], max(0.0, min(left, 0.5)))
        chunk = os.read(read_fd, 64) if ready else b""
        if (ready and not chunk) or (not ready and (left <= 0 or proc.poll() is not None)):
            raise XvfbUnavailable(
                f"Xvfb named no display within {START_TIMEOUT_S:g} s (exit code {proc.poll()})"
            )
        text += chunk
    return int(text.strip())
