"""Debian packages that a test needs and the machine may lack, installed with apt-get on first
use (as the browser test installs chromium)."""

from __future__ import annotations

import os
import shutil
import subprocess

INSTALL_TIMEOUT_S = 900.0
#: apt-get waits this long for the package manager's lock that another install (another test run
#: on the machine) holds, instead of failing at once, s.
LOCK_WAIT = ("-o", f"DPkg::Lock::Timeout={int(INSTALL_TIMEOUT_S) // 2}")


class PackageUnavailable(RuntimeError):
    """A package is missing and could not be installed."""


def ensure_program(names: tuple[str, ...], package: str) -> str:
    """The path of the first of ``names`` on PATH; installs Debian's ``package`` when none is.

    Raises:
        PackageUnavailable: apt-get is missing, fails, or installs none of ``names``.
    """
    path = next((p for p in map(shutil.which, names) if p), None)
    if path:
        return path
    if shutil.which("apt-get") is None:
        raise PackageUnavailable(
            f"none of {names} is installed and apt-get is missing: install "
            f"Debian's {package} package (apt-get install {package})"
        )
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    apt = ["apt-get", *LOCK_WAIT]
    for cmd in ([*apt, "update", "-qq"], [*apt, "install", "-y", "-qq", package]):
        try:
            done = subprocess.run(
                cmd, env=env, capture_output=True, text=True, timeout=INSTALL_TIMEOUT_S, check=False
            )
        except subprocess.TimeoutExpired as exc:
            raise PackageUnavailable(f"{' '.join(cmd)} did not finish in {INSTALL_TIMEOUT_S:.0f} s") from exc
        if done.returncode != 0:
            raise PackageUnavailable(
                f"{' '.join(cmd)} failed ({done.returncode}): {(done.stderr or done.stdout)[-1500:]}"
            )
    path = next((p for p in map(shutil.which, names) if p), None)
    if not path:
        raise PackageUnavailable(f"apt-get install {package} succeeded but none of {names} is on PATH")
    return path
