"""The conventions of every program of [project.scripts]: --version, --log-level, log lines, exit codes."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from pdqik.common.cli import EPILOG, EXIT_FAILURE, EXIT_OK, EXIT_USAGE, version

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


def _run(*cmd: str) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=60, check=False)


@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_every_program_answers_log_level_and_ends_its_help_with_the_exit_codes(name):
    exe = str(Path(sys.executable).with_name(name))
    ok = _run(exe, "--log-level", "debug", "--version")
    assert ok.returncode == 0 and ok.stdout.strip() == f"{name} {version()}", ok.stderr
    bad = _run(exe, "--log-level", "loud", "--version")
    assert bad.returncode == EXIT_USAGE and "invalid choice: 'loud'" in bad.stderr
    helped = _run(exe, "--help")
    assert helped.returncode == 0 and helped.stdout.rstrip().endswith(EPILOG), helped.stdout[-400:]


def test_log_lines_carry_a_time_stamp_the_program_and_the_level_and_respect_the_level():
    code = (
        "import logging\n"
        "from pdqik.common.cli import configure_logging\n"
        "configure_logging('info', 'pdq-x')\n"
        "logging.getLogger('pdqik.x').info('shown')\n"
        "logging.getLogger('pdqik.x').debug('hidden')\n"
    )
    done = _run(sys.executable, "-c", code)
    assert done.stdout == ""
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3} pdq-x INFO shown", lines[0]), lines[0]


def test_the_exit_codes_are_the_documented_ones():
    assert (EXIT_OK, EXIT_FAILURE, EXIT_USAGE) == (0, 1, 2)
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    assert "| 0 | done" in readme and "| 1 | runtime failure" in readme and "| 2 | usage error" in readme
