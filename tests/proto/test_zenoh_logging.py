"""Zenoh's own log lines: switched on from RUST_LOG, errors only without it, on stdout."""

from __future__ import annotations

import os
import subprocess
import sys

from loopback import endpoint, free_port

_SESSION = (
    "from pdqik.proto.zenoh_logging import init_zenoh_logging\n"
    "from pdqik.proto.transport import TransportOptions, open_from_options\n"
    "init_zenoh_logging()\n"
    "init_zenoh_logging()  # a second call changes nothing\n"
    "open_from_options(TransportOptions(listen=({listen!r},))).close()\n"
)


def _run(rust_log: str | None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "RUST_LOG"}
    if rust_log is not None:
        env["RUST_LOG"] = rust_log
    code = _SESSION.format(listen=endpoint(free_port()))
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, env=env, check=False
    )


def test_rust_log_switches_zenohs_own_lines_on():
    done = _run("info")
    assert done.returncode == 0, done.stderr
    assert "zenoh::net::runtime" in done.stdout and "INFO" in done.stdout, done.stdout


def test_without_rust_log_a_session_that_opens_and_closes_writes_nothing():
    done = _run(None)
    assert done.returncode == 0, done.stderr
    assert done.stdout == ""
