"""Where the logger process sends the recording: a file, a viewer, or servers of its own.

Run only in the logger process: a Rerun sink may block its caller (measured with 0.41:
``log`` blocked forever once its buffer filled while ``connect_grpc`` pointed at a port
nobody listened on), which there only makes the ring fill and drop frames.

``rr.serve_grpc`` and ``rr.serve_web_viewer`` bind 0.0.0.0 in rerun-sdk 0.41, so "serve"
uses ``GrpcServerSink(bind_ip=...)`` for the data and the ``rerun`` CLI with ``--bind`` for
the web page, and "spawn" passes ``--bind`` to the spawned viewer.
"""

from __future__ import annotations

import os
import socket
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import rerun as rr

from pdqik.common.processes import stop_child
from pdqik.server.viewer.child_state import started_child_state
from pdqik.server.viewer.errors import ViewerError
from pdqik.server.viewer.options import ViewerOptions

WEB_START_TIMEOUT_S = 20.0
SPAWN_CHECK_S = 3.0  # after spawn() returned, which already waited for the viewer
_POLL_S = 0.05


def rerun_executable() -> str:
    """Path of the ``rerun`` binary shipped in the rerun-sdk wheel."""
    import rerun_cli

    exe = Path(rerun_cli.__file__).with_name("rerun")
    if not exe.is_file():
        raise ViewerError(
            f"the rerun binary is missing at {exe}; reinstall rerun-sdk "
            "(pip install --force-reinstall 'rerun-sdk>=0.41,<0.42')"
        )
    return str(exe)


@dataclass
class OpenSinks:
    """The sinks of one recording stream, and the helper process they may need.

    Attributes:
        endpoints: What a user opens: "path", "grpc_url" and/or "web_url".
        web_viewer: The ``rerun --serve-web`` process of mode "serve".
    """

    endpoints: dict = field(default_factory=dict)
    web_viewer: subprocess.Popen | None = None

    def close(self) -> None:
        """Stops the web viewer process, if any (bounded wait, then kill)."""
        proc, self.web_viewer = self.web_viewer, None
        if proc is not None:
            stop_child(proc, timeout_s=5.0)


def open_sinks(rec: rr.RecordingStream, options: ViewerOptions, default_blueprint) -> OpenSinks:
    """Points ``rec`` at the sink(s) of ``options.mode``.

    Raises:
        ViewerError: the file cannot be written, a port is taken, or the viewer failed to start.
    """
    mode, out = options.mode, OpenSinks()
    try:
        if mode == "save":
            assert options.path is not None  # ViewerOptions refuses mode "save" without a path
            path = Path(options.path).resolve()
            path.parent.mkdir(parents=True, exist_ok=True)
            rec.set_sinks(rr.FileSink(str(path)), default_blueprint=default_blueprint)
            out.endpoints["path"] = str(path)
        elif mode == "connect":
            rec.set_sinks(rr.GrpcSink(options.url), default_blueprint=default_blueprint)
            out.endpoints["grpc_url"] = options.url
        elif mode == "serve":
            _check_port_free(options.bind, options.grpc_port, "gRPC (--rerun-grpc-port)")
            _check_port_free(options.bind, options.web_port, "web viewer (--rerun-web-port)")
            rec.set_sinks(
                rr.GrpcServerSink(
                    bind_ip=options.bind,
                    port=options.grpc_port,
                    server_memory_limit=options.memory_limit or "1GiB",
                ),
                default_blueprint=default_blueprint,
            )
            out.web_viewer = _start_web_viewer(options)
            out.endpoints.update(
                grpc_url=options.grpc_url, web_url=options.web_url, web_viewer_pid=out.web_viewer.pid
            )
        elif mode == "spawn":
            _spawn_viewer(options)
            rec.set_sinks(rr.GrpcSink(options.grpc_url), default_blueprint=default_blueprint)
            out.endpoints.update(grpc_url=options.grpc_url, viewer_log=str(spawn_log_path(options)))
        else:
            raise ViewerError(f"viewer mode {mode!r} has no sink; use save, connect, serve or spawn")
    except ViewerError:
        out.close()
        raise
    except (OSError, ValueError, RuntimeError) as exc:
        out.close()
        raise ViewerError(f"cannot open the Rerun sink of mode {mode!r}: {exc}") from exc
    return out


def _check_port_free(host: str, port: int, what: str) -> None:
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as s:
        try:
            s.bind((host, port))
        except OSError as exc:
            raise ViewerError(
                f"the {what} port {host}:{port} is not free ({exc.strerror}); "
                "pick another port or stop what listens there"
            ) from exc


def _start_web_viewer(options: ViewerOptions) -> subprocess.Popen:
    """``rerun --serve-web --bind IP`` serving only the page; it connects to our gRPC server."""
    log = tempfile.TemporaryFile()  # noqa: SIM115 - the web viewer's output, kept for its error message
    with started_child_state():  # SIGTERM must stop it (OpenSinks.close, Viewer's kill)
        proc = subprocess.Popen(
            [
                rerun_executable(),
                "--serve-web",
                "--bind",
                options.bind,
                "--web-viewer-port",
                str(options.web_port),
                options.grpc_url,
            ],
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
    deadline = time.monotonic() + WEB_START_TIMEOUT_S
    for _ in range(int(WEB_START_TIMEOUT_S / _POLL_S) + 1):
        if proc.poll() is not None:
            log.seek(0)
            text = log.read().decode(errors="replace")[-2000:]
            raise ViewerError(f"the rerun web viewer exited with code {proc.returncode}: {text}")
        if _listening(options.connect_host, options.web_port, 0.0):
            return proc
        if time.monotonic() >= deadline:
            break
        time.sleep(_POLL_S)
    proc.kill()
    proc.wait(timeout=5.0)
    raise ViewerError(
        f"the rerun web viewer did not listen on {options.connect_host}:"
        f"{options.web_port} within {WEB_START_TIMEOUT_S:.0f} s"
    )


def spawn_log_path(options: ViewerOptions) -> Path:
    """Where a spawned viewer's own output goes (it outlives the server's terminal): one file
    per user and port in the temporary folder, appended to."""
    name = f"pdqik-rerun-viewer-{os.getuid()}-{options.grpc_port}.log"
    return Path(tempfile.gettempdir()) / name


def _spawn_viewer(options: ViewerOptions) -> None:
    """A native viewer, detached (it outlives the server), listening on ``bind:grpc_port``:
    stoppable by SIGTERM/Ctrl-C, holding none of the logger's descriptors (see child_state)."""
    import rerun_bindings

    with started_child_state(spawn_log_path(options)):
        rerun_bindings.spawn(
            port=options.grpc_port,
            memory_limit=options.memory_limit or "75%",
            executable_path=rerun_executable(),
            extra_args=["--bind", options.bind],
            extra_env=[("RERUN_APP_ONLY", "true")],
        )
    # spawn() only warns when the viewer never listened (e.g. no DISPLAY): fail here instead,
    # rather than buffer a recording that no viewer will receive.
    if not _listening(options.connect_host, options.grpc_port, SPAWN_CHECK_S):
        raise ViewerError(
            f"the spawned Rerun viewer is not listening on {options.connect_host}:"
            f"{options.grpc_port} (no display? DISPLAY/WAYLAND_DISPLAY unset?); use "
            "--rerun serve and open the web viewer, or --rerun save FILE.rrd"
        )


def _listening(host: str, port: int, timeout_s: float) -> bool:
    """True once something accepts TCP connections on host:port (bounded by timeout_s)."""
    deadline = time.monotonic() + timeout_s
    for _ in range(int(timeout_s / _POLL_S) + 1):
        try:
            with socket.create_connection((host, port), timeout=0.5):
                return True
        except OSError:
            pass
        if time.monotonic() >= deadline:
            return False
        time.sleep(_POLL_S)
    return False
