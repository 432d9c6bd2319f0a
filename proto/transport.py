"""The one Zenoh configuration helper, shared by the server and every client.

A session is configured in three layers, later ones winning:

1. defaults for this project: peer mode, multicast scouting off (a haptic loop
   on loopback must not depend on, or be disturbed by, multicast traffic), a
   deeper transmit queue (TX_QUEUE_DATA_BATCHES), for a server a 64 KiB cap on
   received messages (SERVER_MAX_MESSAGE_BYTES), a quick reconnect (RECONNECT_*),
   and a loopback endpoint (a server listens on ``tcp/127.0.0.1:7447``, a client
   connects there; a session in client mode only connects, to its router) so that
   nothing binds every interface unless asked;
2. an optional Zenoh JSON5 configuration file (``--zenoh-config``), which
   replaces the default endpoints when it names its own;
3. the command-line overrides ``--mode``, ``--listen``, ``--connect`` and
   ``--multicast-scouting``.

This module imports only zenoh and the standard library, so that clients can use
it without casadi or any server module.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import zenoh

from pdqik.proto import link_check
from pdqik.proto.errors import ProtocolError
from pdqik.proto.status import WireStatus

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
MODES = ("peer", "client", "router")
ROLES = ("server", "client")
DEFAULT_OPEN_TIMEOUT_S = 10.0
#: Transmit queue of the data priority, in batches (Zenoh's default: 2). An express message
#: takes a batch of its own, so 2 batches overflow (and drop, under DROP congestion control)
#: as soon as the transmit thread is held up for two messages: measured on the 2-vCPU
#: machine, 5 load clients at 1 kHz lost 50 of 48,307 targets with 2 and none of 48,768
#: with 16. The batches are allocated lazily.
TX_QUEUE_DATA_BATCHES = 16
_TX_QUEUE_DATA_KEY = "transport/link/tx/queue/size/data"
#: The largest message a server's session takes in (Zenoh drops a larger one on arrival and
#: keeps the link up: checked on a peer link and on a router link). 64 KiB, one batch: a
#: Target takes about 220 bytes, and nothing a server receives needs more.
SERVER_MAX_MESSAGE_BYTES = 65536
_RX_MAX_MESSAGE_KEY = "transport/link/rx/max_message_size"
_RETRY_INTERVAL_S = 0.1
#: Reconnect back-off of every session (Zenoh's ``connect/retry``): first retry after
#: RECONNECT_INIT_MS, each next one RECONNECT_FACTOR times later, at most RECONNECT_MAX_MS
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
_RECONNECT_KEY = "connect/retry"
#: What Zenoh's error says when no connect endpoint could be reached (client mode).
_CONNECT_FAILED = "Unable to connect"


class TransportError(ProtocolError):
    """A Zenoh configuration is invalid or a session cannot be opened."""

    status = WireStatus.INTERNAL_ERROR


class NothingListensError(TransportError):
    """No router or server listens on the endpoint (connection refused, no answer, bad name)."""


class TlsHandshakeError(TransportError):
    """A TLS link failed: unknown CA, self-signed or misnamed certificate, client certificate
    required or refused."""


class SessionRefusedError(TransportError):
    """The link came up but the remote refused the Zenoh session (user/password authentication)."""


class TlsFilesError(TransportError):
    """The configuration names TLS certificate or key files that do not exist."""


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
        help="Zenoh JSON5 configuration file (the flags below override it)",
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
    if not path.is_file():
        raise TransportError(
            f"Zenoh configuration file {str(path)!r} does not exist; "
            f"pass the path of a JSON5 file or leave --zenoh-config out"
        )
    try:
        return zenoh.Config.from_file(str(path))
    except zenoh.ZError as exc:
        raise TransportError(
            f"Zenoh configuration file {str(path)!r} is not valid: {exc}; "
            f"fix the JSON5 (see the Zenoh DEFAULT_CONFIG.json5)"
        ) from None


def _has_endpoints(config: zenoh.Config, key: str) -> bool:
    """True when the file set endpoints of its own (not Zenoh's built-in defaults)."""
    text = config.get_json(key)  # JSON text
    if text == zenoh.Config().get_json(key):
        return False
    value = json.loads(text)
    return any(value.values()) if isinstance(value, dict) else bool(value)


def zenoh_config(options: TransportOptions) -> zenoh.Config:
    """Builds the Zenoh configuration for ``options``.

    Raises:
        TransportError: unreadable/invalid file or a value Zenoh rejects.
        TlsFilesError: a TLS certificate or key file it names does not exist.
    """
    from_file = options.config_file is not None
    config = _load_file(options.config_file) if options.config_file is not None else zenoh.Config()
    if options.mode is not None or not from_file:
        _insert(config, "mode", options.mode or "peer")
    _insert(config, "scouting/multicast/enabled", options.multicast_scouting)
    # a file's own value wins below, unless it is Zenoh's default (indistinguishable here)
    _default(config, _TX_QUEUE_DATA_KEY, TX_QUEUE_DATA_BATCHES)
    _default(config, _RECONNECT_KEY, _RECONNECT)
    if options.role == "server":
        _default(config, _RX_MAX_MESSAGE_KEY, SERVER_MAX_MESSAGE_BYTES)
    # a session in client mode is reached through its router: it listens nowhere by default
    client_mode = json.loads(config.get_json("mode")) == "client"
    listen, connect = list(options.listen), list(options.connect)
    file_listens = from_file and _has_endpoints(config, "listen/endpoints")
    file_connects = from_file and _has_endpoints(config, "connect/endpoints")
    if not listen and not file_listens:
        # Zenoh's own default (tcp/[::]:0) binds every interface: never by default.
        listen = [DEFAULT_ENDPOINT] if options.role == "server" and not client_mode else []
        _insert(config, "listen/endpoints", listen)
    elif listen:
        _insert(config, "listen/endpoints", listen)
    if not connect and not file_connects and (options.role == "client" or client_mode):
        connect = [DEFAULT_ENDPOINT]
    if connect:
        _insert(config, "connect/endpoints", connect)
    missing = link_check.missing_tls_files(config)
    if missing:
        raise TlsFilesError(
            f"the TLS files {', '.join(missing)} do not exist; generate them "
            "(docs/secure/make-certs) or fix the paths in the Zenoh configuration file"
        )
    return config


_RECONNECT = {
    "period_init_ms": RECONNECT_INIT_MS,
    "period_max_ms": RECONNECT_MAX_MS,
    "period_increase_factor": RECONNECT_FACTOR,
}


def _default(config: zenoh.Config, key: str, value: object) -> None:
    """Sets ``key`` to this project's default unless the configuration holds a value of its own."""
    if config.get_json(key) == zenoh.Config().get_json(key):
        _insert(config, key, value)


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


def open_from_options(
    options: TransportOptions, *, timeout_s: float = DEFAULT_OPEN_TIMEOUT_S
) -> zenoh.Session:
    """zenoh_config then open_session, naming the endpoints in any error."""
    endpoints = (*options.listen, *options.connect) or (DEFAULT_ENDPOINT,)
    return open_session(zenoh_config(options), timeout_s=timeout_s, describe=endpoints)
