"""The README's secure deployment run by a user who is not root: the folder, the shipped files
and the certificates made as the README says (by root for a group when the tests run as root,
else by the user itself), then pdq-router, pdq-server and an operator (pdq-haptic) started as
that user from another directory; a user outside the group is told which file it cannot read."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time
from pathlib import Path

import pytest

from pdqik.common.processes import stop_child
from pdqik.proto.router import READY_LINE

from certs import MAKE_CERTS
from loopback import free_port
from server_process import REPO

pytestmark = pytest.mark.system

SECURE = REPO / "docs" / "secure"
AS_ROOT = os.geteuid() == 0
#: Who runs the programs when the tests run as root: a user of the group the files are made for.
USER, GROUP = "nobody", "nogroup"
#: A user outside that group.
OUTSIDER = "daemon"
START_S = 120.0  # the user's own solver cache starts cold: the solver is compiled first
RUN_S = 120.0


def _as(user: str | None) -> dict:
    """Popen arguments that run a child as ``user`` (its own group only), or as ourselves."""
    if user is None or not AS_ROOT:
        return {}
    return {"user": user, "group": user if user != USER else GROUP, "extra_groups": []}


def _wait_for(text: str, log: Path, proc: subprocess.Popen, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while text not in log.read_text(errors="replace"):
        assert proc.poll() is None, f"exited with {proc.returncode}: {log.read_text(errors='replace')}"
        assert time.monotonic() < deadline, f"no {text!r} within {timeout_s:g} s: {log.read_text()}"
        time.sleep(0.05)


@pytest.fixture(scope="module")
def place():
    """A temporary folder others may enter (the test's own tmp_path is root's only): the
    deployment's folder (``pdqik``) goes in it, and the user's home and solver cache."""
    base = Path(tempfile.mkdtemp(prefix="pdqik-secure-user-"))
    base.chmod(0o755)
    for sub in ("home", "cache"):
        (base / sub).mkdir()
        if AS_ROOT:
            shutil.chown(base / sub, USER, GROUP)
    yield base
    shutil.rmtree(base, ignore_errors=True)


def _set_up(folder: Path) -> None:
    """The README's set-up lines: the folder, the shipped files, the certificates."""
    files = [*sorted(SECURE.glob("*.json5")), SECURE / "passwords.txt"]
    if AS_ROOT:  # root makes them for a group of users
        steps = [
            ["install", "-d", "-m", "0750", "-g", GROUP, str(folder)],
            ["install", "-m", "0640", "-g", GROUP, *map(str, files), f"{folder}/"],
            ["env", f"GROUP={GROUP}", "bash", str(MAKE_CERTS), str(folder / "certs")],
        ]
    else:  # a user makes them for itself
        steps = [
            ["install", "-d", "-m", "0700", str(folder)],
            ["install", "-m", "0600", *map(str, files), f"{folder}/"],
            ["bash", str(MAKE_CERTS), str(folder / "certs")],
        ]
    for step in steps:
        subprocess.run(step, check=True, capture_output=True, timeout=60)


def _can_run(python: str) -> bool:
    """Whether USER can start ``python`` and import pdqik's server with it."""
    try:
        done = subprocess.run(
            [python, "-c", "import pdqik.server.runtime.app"],
            cwd="/",
            capture_output=True,
            timeout=60,
            check=False,
            **_as(USER),
        )
    except PermissionError:  # it may not even execute it
        return False
    return done.returncode == 0


@pytest.fixture(scope="module")
def python(place) -> str:
    """An interpreter USER can run with this environment's packages: ours, or, where ours lies in
    a folder USER may not enter (a pyenv build under /root), a venv of the system's Python of the
    same version whose .pth file adds our site-packages."""
    if _can_run(sys.executable):
        return sys.executable
    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    system = shutil.which(f"python{version}", path="/usr/local/bin:/usr/bin:/bin")
    if system is None:
        pytest.skip(f"{USER} cannot run {sys.executable} and there is no system python{version}")
    shim = place / "python"
    subprocess.run([system, "-m", "venv", "--without-pip", str(shim)], check=True, timeout=120)
    ours = sysconfig.get_paths()["purelib"]
    pth = shim / "lib" / f"python{version}" / "site-packages" / "pdqik-tests.pth"
    pth.write_text(f"import site; site.addsitedir({ours!r})\n", encoding="utf-8")
    assert _can_run(str(shim / "bin" / "python")), f"{USER} cannot run {shim}/bin/python"
    return str(shim / "bin" / "python")


@pytest.fixture(scope="module")
def deployment(place, python):
    """(folder, endpoint, environment, python): router and server running as USER through the
    folder."""
    folder = place / "pdqik"
    _set_up(folder)
    endpoint = f"tls/127.0.0.1:{free_port()}"
    env = {**os.environ, "HOME": str(place / "home"), "PDQIK_CACHE_DIR": str(place / "cache")}
    run = {"cwd": "/", "env": env, "stderr": subprocess.STDOUT, **_as(USER)}  # not the repo
    router_log, server_log = place / "router.log", place / "server.log"

    def start(module: str, log: Path, *args: str) -> subprocess.Popen:
        with open(log, "wb") as out:
            return subprocess.Popen([python, "-m", module, *args], stdout=out, **run)

    router = start(
        "pdqik.proto.router", router_log, "--zenoh-config", str(folder / "router.json5"), "--listen", endpoint
    )
    server = None
    try:
        _wait_for(READY_LINE, router_log, router, 30.0)
        robot = str(REPO / "robots" / "paper3.toml")
        server = start(
            "pdqik.server.runtime.app",
            server_log,
            "--robot",
            robot,
            "--zenoh-config",
            str(folder / "server.json5"),
            "--connect",
            endpoint,
            "--log-every-s",
            "0",
            "--idle-latency-us",
            "off",
        )
        _wait_for("serving paper3", server_log, server, START_S)
        yield folder, endpoint, env, python
    finally:
        if server is not None:
            assert stop_child(server, 10.0) == 0, server_log.read_text(errors="replace")
        assert stop_child(router, 10.0) == 0, router_log.read_text(errors="replace")


def _operator(deployment, user: str | None) -> subprocess.CompletedProcess:
    folder, endpoint, env, python = deployment
    argv = [
        python,
        "-m",
        "pdqik.client.haptic.cli",
        "--zenoh-config",
        str(folder / "operator.json5"),
        "--connect",
        endpoint,
        "--seconds",
        "0.5",
        "--approach-timeout-s",
        "60",  # at the motion limits: longer on a loaded machine
        "--quiet",
    ]
    return subprocess.run(
        argv, cwd="/", env=env, capture_output=True, text=True, timeout=RUN_S, check=False, **_as(user)
    )


def test_router_server_and_operator_run_as_a_user_who_is_not_root(deployment):
    done = _operator(deployment, USER if AS_ROOT else None)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "answered" in done.stdout and "Traceback" not in done.stderr


def test_the_keys_are_readable_by_the_user_or_its_group_and_by_nobody_else(deployment):
    folder, *_ = deployment
    for path in (folder, folder / "certs", folder / "certs" / "operator.key", folder / "operator.json5"):
        assert path.stat().st_mode & 0o007 == 0, path  # nothing for others
    assert (folder / "certs" / "ca.key").stat().st_mode & 0o077 == 0  # the CA's key: its owner's
    if AS_ROOT:
        assert (folder / "certs" / "operator.key").stat().st_mode & 0o040  # the group reads it


@pytest.mark.skipif(not AS_ROOT, reason="running a child as another user needs root")
def test_a_user_outside_the_group_is_told_which_file_it_cannot_read(deployment):
    folder, *_ = deployment
    done = _operator(deployment, OUTSIDER)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "Traceback" not in done.stderr
    assert f"'{folder}/operator.json5' cannot be read by user {OUTSIDER} (uid 1)" in done.stderr
