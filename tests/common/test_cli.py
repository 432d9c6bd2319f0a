"""Every program of [project.scripts] answers --version with its name and the installed version."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from pdqik.common.cli import version

REPO = Path(__file__).resolve().parents[2]
SCRIPTS = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"]["scripts"]


def test_the_version_is_the_installed_distributions():
    from importlib import metadata

    assert version() == metadata.version("pdqik") != "unknown"


@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_every_program_answers_version(name):
    exe = Path(sys.executable).with_name(name)
    done = subprocess.run([str(exe), "--version"], capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"{name} {version()}"
