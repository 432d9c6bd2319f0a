"""A program that needs an extra says which one to install: one line, the documented exit status,
no traceback (pdq-server and pdq-bench on a client-only install, without casadi)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from pdqik.common.cli import EXIT_FAILURE
from pdqik.common.extras import MissingExtraError, missing_modules, require_extra

REPO = Path(__file__).resolve().parents[2]
#: Imported at interpreter start-up from PYTHONPATH: casadi becomes unimportable, as on a
#: client-only install (a None entry in sys.modules is Python's own way to block an import).
BLOCK_CASADI = "import sys\nsys.modules['casadi'] = None\n"


def test_a_missing_module_names_the_extra_and_the_command_that_installs_it():
    with pytest.raises(
        MissingExtraError,
        match=r"^pdq-x needs no_such_module_pdqik, .* install the "
        r"'server' extra: pip install '\.\[server\]' in the pdqik checkout$",
    ):
        require_extra("pdq-x", "server", "numpy", "no_such_module_pdqik")
    require_extra("pdq-x", "server", "numpy")  # installed: nothing raised
    assert missing_modules("numpy", "no_such_module_pdqik", "no_such.child") == [
        "no_such_module_pdqik",
        "no_such.child",
    ]


@pytest.fixture
def without_casadi(tmp_path):
    """An environment in which a child Python cannot import casadi."""
    (tmp_path / "sitecustomize.py").write_text(BLOCK_CASADI, encoding="utf-8")
    path = os.pathsep.join(p for p in (str(tmp_path), os.environ.get("PYTHONPATH")) if p)
    return {**os.environ, "PYTHONPATH": path}


@pytest.mark.parametrize(
    "argv",
    [
        ("pdq-server", "--robot", str(REPO / "robots" / "paper3.toml"), "--listen", "tcp/127.0.0.1:1"),
        ("pdq-bench", "solver", "--sections", "3"),
    ],
    ids=["pdq-server", "pdq-bench"],
)
def test_the_installed_entry_point_without_casadi_prints_one_line_naming_the_server_extra(
    argv, without_casadi
):
    exe = Path(sys.executable).with_name(argv[0])
    check = subprocess.run(
        [sys.executable, "-c", "import casadi"],
        env=without_casadi,
        capture_output=True,
        timeout=60,
        check=False,
    )
    assert check.returncode != 0  # the block works
    done = subprocess.run(
        [str(exe), *argv[1:]], env=without_casadi, capture_output=True, text=True, timeout=60, check=False
    )
    assert done.returncode == EXIT_FAILURE, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert "Traceback" not in done.stderr and done.stdout == ""
    assert f"{argv[0]} needs casadi" in lines[0] and "pip install '.[server]'" in lines[0]
    assert " ERROR " in lines[0]  # a log line of the program's own format
