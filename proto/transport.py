"""The one Zenoh configuration helper, shared by the server and every client.

A session is configured in three layers, later ones winning:

1. pdqik's own Zenoh configuration of the role, a JSON5 file shipped beside this module
   (PROJECT_CONFIG_FILES: ``zenoh-server.json5``, ``zenoh-client.json5``): peer mode,
   multicast scouting off (a haptic loop on loopback must not depend on, or be disturbed by,
   multicast traffic), a deeper transmit queue (TX_QUEUE_DATA_BATCHES), for a server a 64 KiB
   cap on received messages (SERVER_MAX_MESSAGE_BYTES), a quick reconnect (RECONNECT_*), and
   a loopback endpoint (a server
   listens on ``tcp/127.0.0.1:7447``, a client connects there) so that nothing binds every
   interface unless asked (a session in client mode only connects, to its router, and
   listens nowhere unless told to). The client file is also the starting point for clients of
   your own;
2. an optional Zenoh JSON5 configuration file (``--zenoh-config``), which replaces the
   project's file: every setting of the project's file that it leaves at Zenoh's default is
   taken from the project's file (its own endpoints, queue depth, ... win); a relative path
   of a file it names (TLS certificates and keys, the password dictionary) is taken from the
   file's own folder (config_files.py);
3. the command-line overrides ``--mode``, ``--listen``, ``--connect`` and
   ``--multicast-scouting``.

This module imports only zenoh and the standard library, so that clients can use
it without casadi or any server module.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import re
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import zenoh

from pdqik.proto import config_files, link_check
from pdqik.proto.errors import ProtocolError
from pdqik.proto.status import WireStatus

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
MODES = ("peer", "client", "router")
ROLES = ("server", "client")
DEFAULT_OPEN_TIMEOUT_S = 10.0
#: pdqik's own Zenoh configuration of each role (layer 1), shipped beside this module.
PROJECT_CONFIG_FILES = {role: Path(__file__).resolve().parent / f"zenoh-{role}.json5" for role in ROLES}
#: Transmit queue of the data priority in both project files, in batches (Zenoh's default: 2). An
#: express message
#: takes a batch of its own, so 2 batches overflow (and drop, under DROP congestion control)
#: as soon as the transmit thread is held up for two messages: measured on the 2-vCPU
#: machine, 5 load clients at 1 kHz lost 50 of 48,307 targets with 2 and none of 48,768
#: with 16. The batches are allocated lazily.
TX_QUEUE_DATA_BATCHES = 16
#: The largest message a server's session takes in, bytes, in the server's project file (Zenoh
#: drops a larger one on arrival and keeps the link up: checked on a peer link and on a router
#: link). 64 KiB, one batch: a Target takes about 220 bytes, and nothing a server receives needs
#: more.
SERVER_MAX_MESSAGE_BYTES = 65536
_RETRY_INTERVAL_S = 0.1
#: Zenoh's error when a listen endpoint cannot be bound: "Can not create a new TCP listener bound
#: to tcp/127.0.0.1:7447: [127.0.0.1:7447: Address already in use (os error 98) at ...".
_LISTEN_FAILURE = re.compile(
    r"create a new \w+ listener bound to (?P<endpoint>\S+?): \[[^\]]*?: (?P<why>[^\[\]]*?) \(os error"
)
_IN_USE = ("Address already in use", "address in use")
#: Reconnect back-off of every session (Zenoh's ``connect/retry``, set in both project files):
#: first retry after RECONNECT_INIT_MS, each next one RECONNECT_FACTOR times later, at most RECONNECT_MAX_MS
#: apart. Zenoh's own (1 s doubling to 4 s) left a client 1.5 s (router restarted after a
#: 1 s outage) to 3.6 s (peer server restarted) without answers after the other side was
#: ready again; with these, measured on the 2-vCPU machine (pdq-bench reconnect), the first
#: fresh answer comes within about RECONNECT_MAX_MS of it. The cost while the other side is
#: away: one refused TCP connect per 250 ms. A kill closes the socket and is seen at once
#: (presence lost in ~4 ms); Zenoh's link lease (transport/link/tx/lease, 10 s) is left
#: alone: it only detects a link that goes silent, and a shorter one would cut a server
#: stalled for seconds (pdq-bench attack --kind stop) instead of letting it resume.
RECONNECT_INIT_MS = 50
RECONNECT_MAX_MS = 250
RECONNECT_FACTOR = 1.5
#: What Zenoh's error says when no connect endpoint could be reached (client mode).
_CONNECT_FAILED = "Unable to connect"


class TransportError(ProtocolError):
    """A Zenoh configuration is invalid or a session cannot be opened."""

    status = WireStatus.INTERNAL_ERROR


class ListenError(TransportError):
    """A listen endpoint cannot be bound: it is in use, or not an address of this machine."""


class NothingListensError(TransportError):
    """No router or server listens on the endpoint (connection refused, no answer, bad name)."""


class TlsHandshakeError(TransportError):
    """A TLS link failed: unknown CA, self-signed or misnamed certificate, client certificate
    required or refused."""


class SessionRefusedError(TransportError):
    """The link came up but the remote refused the Zenoh session (user/password authentication)."""


class TlsFilesError(TransportError):
    """The configuration names TLS certificate or key files (or a password dictionary) that do
    not exist, or that the user the program runs as may not read."""


_LINK_ERRORS: dict[str, type[TransportError]] = {
    link_check.NOTHING_LISTENS: NothingListensError,
    link_check.TLS_FAILED: TlsHandshakeError,
    link_check.SESSION_REFUSED: SessionRefusedError,
}


def link_error(problem: link_check.LinkProblem) -> TransportError:
    """The named error of a link's problem."""
    return _LINK_ERRORS[problem.kind](f"cannot reach {problem.endpoint}: {problem.message}")


@dataclass(frozen=True, slots=True)
class TransportOptions:
    """How to configure one Zenoh session (see the module docstring for the layers).

    Attributes:
        role: "server" (listens on DEFAULT_ENDPOINT unless told otherwise) or
            "client" (connects to DEFAULT_ENDPOINT unless told otherwise).
        config_file: A Zenoh JSON5 configuration file, or None.
        mode: "peer", "client" or "router"; None keeps the file's (or peer).
        listen: Endpoints to listen on, e.g. ("tcp/127.0.0.1:7447",); empty
            keeps the file's, or the role's default.
        connect: Endpoints to connect to; empty keeps the file's, or the role's
            default.
        multicast_scouting: Enable multicast scouting (off unless asked).
    """

    role: str = "server"
    config_file: Path | None = None
    mode: str | None = None
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    multicast_scouting: bool = False

    def __post_init__(self) -> None:
        if self.role not in ROLES:
            raise TransportError(
                f"role {self.role!r} is not one of {ROLES}; pass 'server' "
                f"for a process that others connect to, else 'client'"
            )
        if self.mode is not None and self.mode not in MODES:
            raise TransportError(
                f"Zenoh mode {self.mode!r} is not one of {MODES}; use 'peer' unless you run a Zenoh router"
            )
        for endpoint in (*self.listen, *self.connect):
            if not isinstance(endpoint, str) or "/" not in endpoint:
                raise TransportError(
                    f"endpoint {endpoint!r} is not a Zenoh locator; write it as "
                    f"<protocol>/<address>:<port>, e.g. {DEFAULT_ENDPOINT!r}"
                )


def add_zenoh_arguments(parser: argparse.ArgumentParser) -> None:
    """Adds --zenoh-config, --mode, --listen, --connect and --multicast-scouting."""
    group = parser.add_argument_group("Zenoh")
    group.add_argument(
        "--zenoh-config",
        type=Path,
        default=None,
        metavar="FILE",
        help="Zenoh JSON5 configuration file to use instead of pdqik's own (zenoh-server.json5 or "
        "zenoh-client.json5, installed with pdqik.proto); what it leaves at Zenoh's defaults is "
        "still taken from pdqik's, and the flags below override both",
    )
    group.add_argument(
        "--mode", choices=MODES, default=None, help="Zenoh session mode (default: the file's, else peer)"
    )
    group.add_argument(
        "--listen",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help=f"endpoint to listen on, repeatable (server default: {DEFAULT_ENDPOINT}, loopback only)",
    )
    group.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help=f"endpoint to connect to, repeatable (client default: {DEFAULT_ENDPOINT})",
    )
    group.add_argument(
        "--multicast-scouting", action="store_true", help="enable Zenoh multicast scouting (off by default)"
    )


def options_from_args(args: argparse.Namespace, role: str) -> TransportOptions:
    """TransportOptions from the arguments added by add_zenoh_arguments."""
    return TransportOptions(
        role=role,
        config_file=args.zenoh_config,
        mode=args.mode,
        listen=tuple(args.listen),
        connect=tuple(args.connect),
        multicast_scouting=bool(args.multicast_scouting),
    )


def _insert(config: zenoh.Config, key: str, value: object) -> None:
    try:
        config.insert_json5(key, json.dumps(value))
    except zenoh.ZError as exc:
        raise TransportError(
            f"Zenoh rejected {key} = {value!r}: {exc}; check the value "
            f"against the Zenoh configuration reference"
        ) from None


def _load_file(path: Path) -> zenoh.Config:
    try:
        exists = path.is_file()
    except PermissionError:
        exists = True  # a folder on its way that this user may not enter: said below
    if not exists:
        raise TransportError(
            f"Zenoh configuration file {str(path)!r} does not exist; "
            f"pass the path of a JSON5 file or leave --zenoh-config out"
        )
    if not os.access(path, os.R_OK):
        raise TransportError(f"Zenoh configuration file {config_files.unreadable(repr(str(path)))}")
    try:
        return zenoh.Config.from_file(str(path))
    except zenoh.ZError as exc:
        raise TransportError(
            f"Zenoh configuration file {str(path)!r} is not valid: {exc}; "
            f"fix the JSON5 (see the Zenoh DEFAULT_CONFIG.json5)"
        ) from None


def _differences(ours: object, theirs: object, key: str) -> Iterator[tuple[str, object]]:
    """(key path, value) of every leaf of ``ours`` that differs from ``theirs``."""
    if isinstance(ours, dict) and isinstance(theirs, dict):
        for name, value in ours.items():
            yield from _differences(value, theirs.get(name), f"{key}/{name}" if key else name)
    elif ours != theirs:
        yield key, ours


@functools.cache
def project_settings(role: str) -> tuple[tuple[str, str], ...]:
    """What the project's file of ``role`` sets: (key path, JSON value) of every setting in it
    that differs from Zenoh's default, e.g. ``("transport/link/tx/queue/size/data", "16")``."""
    ours = json.loads(str(_load_file(PROJECT_CONFIG_FILES[role])))
    theirs = json.loads(str(zenoh.Config()))
    return tuple((key, json.dumps(value)) for key, value in _differences(ours, theirs, ""))


def _fill_from_project(config: zenoh.Config, role: str) -> None:
    """Takes every setting of the project's file that ``config`` leaves at Zenoh's default (a
    value written out equal to the default cannot be told from one left out)."""
    zenoh_default = zenoh.Config()
    for key, value in project_settings(role):
        if json.loads(config.get_json(key)) == json.loads(zenoh_default.get_json(key)):
            _insert(config, key, json.loads(value))


def _has_endpoints(config: zenoh.Config, key: str) -> bool:
    """True when ``config`` names endpoints of its own (not Zenoh's built-in defaults)."""
    text = config.get_json(key)  # JSON text
    if text == zenoh.Config().get_json(key):
        return False
    value = json.loads(text)
    return any(value.values()) if isinstance(value, dict) else bool(value)


def zenoh_config(options: TransportOptions) -> zenoh.Config:
    """Builds the Zenoh configuration for ``options`` (see the module docstring for the layers).

    Raises:
        TransportError: unreadable/invalid file or a value Zenoh rejects.
        TlsFilesError: a TLS or password file it names does not exist or cannot be read.
    """
    own_listen = False  # whether a file of the user's names listen endpoints of its own
    if options.config_file is None:
        config = _load_file(PROJECT_CONFIG_FILES[options.role])
    else:
        config = _load_file(options.config_file)
        config_files.resolve_relative(config, options.config_file.absolute().parent)
        own_listen = _has_endpoints(config, "listen/endpoints")
        _fill_from_project(config, options.role)
    if options.mode is not None:
        _insert(config, "mode", options.mode)
    _insert(config, "scouting/multicast/enabled", options.multicast_scouting)
    if json.loads(config.get_json("mode")) == "client":
        # a session in client mode is reached through its router: it listens nowhere by default
        if not own_listen:
            _insert(config, "listen/endpoints", [])
        if not _has_endpoints(config, "connect/endpoints"):
            _insert(config, "connect/endpoints", [DEFAULT_ENDPOINT])
    if options.listen:
        _insert(config, "listen/endpoints", list(options.listen))
    if options.connect:
        _insert(config, "connect/endpoints", list(options.connect))
    _check_files(config)
    return config


def _check_files(config: zenoh.Config) -> None:
    problem = config_files.problem(config)
    if problem is not None:
        raise TlsFilesError(problem)


def _mode_endpoints(config: zenoh.Config, key: str) -> list[str]:
    """The endpoints of ``key`` (listen/endpoints, connect/endpoints) for the config's own mode."""
    value = json.loads(config.get_json(key))
    if isinstance(value, dict):  # Zenoh's per-mode form: {"router": [...], "peer": [...], ...}
        value = value.get(json.loads(config.get_json("mode")) or "peer")
    return [str(e) for e in (value or [])]


def endpoint_lines(config: zenoh.Config) -> list[str]:
    """What a session of ``config`` listens on and connects to, one line per endpoint, for a
    program's start-up log: ``listening on tcp/127.0.0.1:7447``, ``connecting to ...``."""
    return [f"listening on {e}" for e in _mode_endpoints(config, "listen/endpoints")] + [
        f"connecting to {e}" for e in _mode_endpoints(config, "connect/endpoints")
    ]


def open_session(
    config: zenoh.Config,
    *,
    timeout_s: float = DEFAULT_OPEN_TIMEOUT_S,
    describe: Sequence[str] = (),
) -> zenoh.Session:
    """Opens a session, retrying until ``timeout_s`` while nothing listens yet.

    A client-mode session fails at once when its endpoint has no listener (a peer
    keeps trying in the background instead), so a client started before its
    server retries here. A failed connect is probed for its cause (link_check): a TLS
    failure or a refused session is raised at once, since retrying mends neither.

    Args:
        config: From zenoh_config.
        timeout_s: How long to keep retrying, s (>= 0).
        describe: Endpoints to name in the error message.

    Returns:
        The open session; close it (or use it in ``with``), or the process hangs at exit.

    Raises:
        ListenError: a listen endpoint cannot be bound (at once, without retrying).
        NothingListensError: nothing listened on the endpoints within ``timeout_s``.
        TlsHandshakeError: a TLS link failed (the message names the certificate problem).
        SessionRefusedError: the link came up twice but the session was refused (authentication).
        TransportError: any other failure, still there after ``timeout_s``.
    """
    deadline = time.monotonic() + max(0.0, timeout_s)
    links_up = 0
    while True:
        try:
            return zenoh.open(config)
        except zenoh.ZError as exc:
            failure = str(exc)
        _raise_if_cannot_listen(failure)  # waiting would not help: say so at once
        problem = link_check.diagnose(config) if _CONNECT_FAILED in failure else None
        if problem is not None and problem.kind != link_check.NOTHING_LISTENS:
            raise link_error(problem)
        if problem is None and _CONNECT_FAILED in failure:
            links_up += 1  # twice: not a server that came up between the attempt and the probe
            if links_up >= 2:
                endpoints = link_check.connect_endpoints(config)
                raise link_error(link_check.refused_session(endpoints[0], link_check.LinkSettings.of(config)))
        if time.monotonic() >= deadline:
            if problem is not None:
                raise NothingListensError(
                    f"cannot reach {problem.endpoint} within {timeout_s:g} s: {problem.message}"
                )
            where = ", ".join(describe) or "the configured endpoints"
            raise TransportError(
                f"cannot open a Zenoh session to {where} within {timeout_s:g} s: {failure}; "
                f"start the server first, or check --connect/--listen and the mode"
            )
        time.sleep(_RETRY_INTERVAL_S)


def _raise_if_cannot_listen(text: str) -> None:
    """Raises ListenError when Zenoh's error ``text`` says that a listen endpoint cannot be bound."""
    found = _LISTEN_FAILURE.search(text)
    if found is None:
        return
    endpoint, why = found["endpoint"], found["why"]
    if any(phrase in why for phrase in _IN_USE):
        raise ListenError(
            f"cannot listen on {endpoint}: the address is in use (another pdq-server, or another "
            f"program, listens there); stop that program, or pass --listen with a free port, "
            f"e.g. --listen tcp/127.0.0.1:7448"
        )
    raise ListenError(
        f"cannot listen on {endpoint}: {why}; pass --listen with an address of this machine and a "
        f"port this user may bind, e.g. --listen {DEFAULT_ENDPOINT}"
    )


def open_from_options(
    options: TransportOptions, *, timeout_s: float = DEFAULT_OPEN_TIMEOUT_S
) -> zenoh.Session:
    """zenoh_config then open_session, naming the endpoints in any error."""
    endpoints = (*options.listen, *options.connect) or (DEFAULT_ENDPOINT,)
    return open_session(zenoh_config(options), timeout_s=timeout_s, describe=endpoints)
