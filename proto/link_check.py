"""Why a Zenoh link does not come up: the cause, probed from Python, of a failed connect.

Zenoh reports a failed connect as "Unable to connect to any of [...]" (client mode) or not at
all (peer mode: it retries in the background); the cause goes only to its log. This module
finds the cause itself, for one endpoint, the way Zenoh's link would meet it:

1. ``tcp/`` and ``tls/``: a TCP connect. Refused: nothing listens; no answer: the address or
   a firewall; a name that does not resolve.
2. ``tls/``: a TLS handshake with the session's own CA, client certificate and name check,
   then a short read, where a TLS 1.3 server's refusal of the client certificate arrives:
   unknown CA, a self-signed certificate, a name the certificate is not valid for, a client
   certificate required (mutual TLS) or refused. Zenoh (rustls) also refuses a self-signed
   certificate that Python accepts (a CA used as a server's certificate): checked by name.
3. ``tcp/`` to a TLS listener: a handshake without verification that succeeds means the
   endpoint speaks TLS.
4. A link that comes up but a session still refused: user/password authentication (or the
   remote's limits).

Other protocols (udp, quic, ws, unix sockets) are not probed. This module imports only zenoh
(for the configuration's values) and the standard library.
"""

from __future__ import annotations

import json
import socket
import ssl
from dataclasses import dataclass

import zenoh

#: How long one probe waits for a TCP connect, a handshake or the server's verdict, s.
PROBE_TIMEOUT_S = 1.0
#: After a TLS 1.3 handshake the server's verdict on the client certificate comes with its
#: first record; a server that accepted it sends nothing (it waits for Zenoh's InitSyn), s.
VERDICT_WAIT_S = 0.3
#: OpenSSL's verification codes that have their own advice.
_UNKNOWN_ISSUER, _SELF_SIGNED, _SELF_SIGNED_IN_CHAIN = 20, 18, 19
_EXPIRED, _HOST_MISMATCH, _IP_MISMATCH = 10, 62, 64
_TLS = "transport/link/tls"
#: OpenSSL's names of the alerts a server sends when it refuses the client's certificate.
_REFUSED_CERTIFICATE = ("UNKNOWN_CA", "DECRYPT_ERROR", "BAD_CERTIFICATE", "CERTIFICATE_UNKNOWN")

#: Kinds of LinkProblem.
NOTHING_LISTENS, TLS_FAILED, SESSION_REFUSED = "refused", "tls", "session"


@dataclass(frozen=True, slots=True)
class LinkProblem:
    """Why a link to an endpoint does not come up.

    Attributes:
        kind: NOTHING_LISTENS, TLS_FAILED or SESSION_REFUSED.
        endpoint: The endpoint probed, e.g. "tls/127.0.0.1:7447".
        message: The cause and what to do.
    """

    kind: str
    endpoint: str
    message: str


@dataclass(frozen=True, slots=True)
class LinkSettings:
    """What a session's configuration says about its links (paths as given, None = unset).

    Attributes:
        root_ca: transport/link/tls/root_ca_certificate.
        certificate: transport/link/tls/connect_certificate.
        private_key: transport/link/tls/connect_private_key.
        mtls: transport/link/tls/enable_mtls (a connector sends its certificate only then).
        verify_name: transport/link/tls/verify_name_on_connect (Zenoh's default: true).
        user: transport/auth/usrpwd/user.
    """

    root_ca: str | None = None
    certificate: str | None = None
    private_key: str | None = None
    mtls: bool = False
    verify_name: bool = True
    user: str | None = None

    @classmethod
    def of(cls, config: zenoh.Config) -> LinkSettings:
        """The settings of a built configuration."""
        tls = json.loads(config.get_json(_TLS))
        verify = tls.get("verify_name_on_connect")
        return cls(
            root_ca=tls.get("root_ca_certificate"),
            certificate=tls.get("connect_certificate"),
            private_key=tls.get("connect_private_key"),
            mtls=bool(tls.get("enable_mtls")),
            verify_name=True if verify is None else bool(verify),
            user=json.loads(config.get_json("transport/auth/usrpwd/user")),
        )


def connect_endpoints(config: zenoh.Config) -> list[str]:
    """The endpoints a configuration connects to (a per-mode dict's lists joined)."""
    value = json.loads(config.get_json("connect/endpoints"))
    if isinstance(value, dict):
        return [e for eps in value.values() for e in (eps or [])]
    return list(value or [])


def split_endpoint(endpoint: str) -> tuple[str, str, int] | None:
    """(protocol, host, port) of ``proto/host:port[?...][#...]``, or None for another form."""
    proto, _, rest = endpoint.partition("/")
    address = rest.split("?", 1)[0].split("#", 1)[0]
    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit() or not host:
        return None
    return proto, host.strip("[]"), int(port)


def diagnose(config: zenoh.Config, timeout_s: float = PROBE_TIMEOUT_S) -> LinkProblem | None:
    """The first connect endpoint of ``config`` whose link fails, with the cause; None when
    every probed endpoint's link comes up (or none can be probed)."""
    settings = LinkSettings.of(config)
    for endpoint in connect_endpoints(config):
        problem = probe(endpoint, settings, timeout_s)
        if problem is not None:
            return problem
    return None


def explain_unconnected(config: zenoh.Config, timeout_s: float = PROBE_TIMEOUT_S) -> LinkProblem:
    """Why a session of ``config`` connected to nothing: a link's failure, else (every link
    comes up) a session refused over the first endpoint."""
    problem = diagnose(config, timeout_s)
    if problem is not None:
        return problem
    endpoints = connect_endpoints(config)
    return refused_session(endpoints[0] if endpoints else "its endpoints", LinkSettings.of(config))


def probe(endpoint: str, settings: LinkSettings, timeout_s: float = PROBE_TIMEOUT_S) -> LinkProblem | None:
    """Why the link to ``endpoint`` fails, or None when it comes up (or is not probed)."""
    parts = split_endpoint(endpoint)
    if parts is None or parts[0] not in ("tcp", "tls"):
        return None
    proto, host, port = parts
    try:
        raw = socket.create_connection((host, port), timeout=timeout_s)
    except OSError as exc:
        return LinkProblem(NOTHING_LISTENS, endpoint, _connect_failure(host, port, exc, timeout_s))
    with raw:
        if proto == "tls":
            return _tls_problem(raw, endpoint, host, settings, timeout_s)
        if _speaks_tls(raw, host, timeout_s):
            return LinkProblem(
                TLS_FAILED,
                endpoint,
                f"{host}:{port} speaks TLS, but the endpoint is {endpoint!r}: connect with "
                f"'tls/{host}:{port}' and the CA's certificate (transport/link/tls/root_ca_certificate)",
            )
    return None


def refused_session(endpoint: str, settings: LinkSettings) -> LinkProblem:
    """The problem of a session refused over a link that came up."""
    if settings.user:
        cause = (
            f"the user/password of user {settings.user!r} was not accepted "
            "(transport/auth/usrpwd): check them against the router's dictionary_file"
        )
    else:
        cause = (
            "it requires user/password authentication: set transport/auth/usrpwd/user and "
            "password in the --zenoh-config file"
        )
    message = f"the link to {endpoint} came up but the Zenoh session was refused: {cause}"
    return LinkProblem(SESSION_REFUSED, endpoint, message)


def _connect_failure(host: str, port: int, exc: OSError, timeout_s: float) -> str:
    if isinstance(exc, ConnectionRefusedError):
        return (
            f"nothing listens on {host}:{port} (connection refused): start the router or server "
            "there first, or fix --connect"
        )
    if isinstance(exc, socket.gaierror):
        return f"the host name {host!r} does not resolve ({exc.strerror}); fix --connect"
    if isinstance(exc, TimeoutError):
        return (
            f"{host}:{port} did not answer within {timeout_s:g} s: the address is wrong or a "
            "firewall drops the connection; fix --connect"
        )
    return f"cannot connect to {host}:{port}: {exc}; fix --connect"


def _speaks_tls(raw: socket.socket, host: str, timeout_s: float) -> bool:
    """True when a TLS handshake (no verification) succeeds on ``raw`` (which it consumes)."""
    ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_CLIENT)
    ctx.check_hostname, ctx.verify_mode = False, ssl.CERT_NONE
    raw.settimeout(timeout_s)
    try:
        with ctx.wrap_socket(raw, server_hostname=host):
            return True
    except (OSError, ssl.SSLError):
        return False


def _context(settings: LinkSettings) -> ssl.SSLContext:
    ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_CLIENT)
    ctx.check_hostname = settings.verify_name
    if settings.root_ca:
        ctx.load_verify_locations(settings.root_ca)
    else:
        ctx.load_default_certs()  # Zenoh uses the WebPKI roots then
    if settings.mtls and settings.certificate and settings.private_key:
        ctx.load_cert_chain(settings.certificate, settings.private_key)
    return ctx


def _tls_problem(
    raw: socket.socket, endpoint: str, host: str, settings: LinkSettings, timeout_s: float
) -> LinkProblem | None:
    raw.settimeout(timeout_s)
    try:
        link = _context(settings).wrap_socket(raw, server_hostname=host)
    except ssl.SSLCertVerificationError as exc:
        return LinkProblem(TLS_FAILED, endpoint, _advice(endpoint, exc.verify_code, host, settings))
    except ssl.SSLError as exc:
        return LinkProblem(TLS_FAILED, endpoint, _alert_advice(endpoint, str(exc.reason), settings))
    except OSError as exc:  # a timeout included: the other side does not speak TLS
        return LinkProblem(
            TLS_FAILED,
            endpoint,
            f"the TLS handshake with {endpoint} got no TLS answer ({exc or type(exc).__name__}): "
            "is it a tcp/ listener? connect with the protocol it listens on",
        )
    with link:
        return _verdict(link, endpoint, host, settings)


def _verdict(link: ssl.SSLSocket, endpoint: str, host: str, settings: LinkSettings) -> LinkProblem | None:
    """After a handshake: Zenoh's refusal of a self-signed certificate, or the server's of ours."""
    if _self_signed(link.getpeercert()):
        return LinkProblem(TLS_FAILED, endpoint, _advice(endpoint, _SELF_SIGNED, host, settings))
    link.settimeout(VERDICT_WAIT_S)
    try:
        link.recv(1)  # a refused client certificate arrives here as an alert
    except ssl.SSLError as exc:
        return LinkProblem(TLS_FAILED, endpoint, _alert_advice(endpoint, str(exc.reason), settings))
    except OSError:
        pass  # no verdict (a timeout): the server accepted us and waits for Zenoh's first message
    return None


def _self_signed(cert: dict | None) -> bool:
    return cert is not None and bool(cert) and cert.get("issuer") == cert.get("subject")


def _advice(endpoint: str, code: int, host: str, settings: LinkSettings) -> str:
    ca = settings.root_ca or "the system's roots (no root_ca_certificate set)"
    causes = {
        _UNKNOWN_ISSUER: f"its certificate is not signed by the CA in {ca} (unknown CA): give the CA "
        "that signed the server's certificate as transport/link/tls/root_ca_certificate",
        _SELF_SIGNED: "it presents a self-signed certificate, which Zenoh refuses as a server's "
        "certificate: sign a leaf certificate with a CA (docs/secure/make-certs) and listen with it",
        _SELF_SIGNED_IN_CHAIN: f"its chain ends in a self-signed CA that is not {ca}: give that CA "
        "as transport/link/tls/root_ca_certificate",
        _EXPIRED: "its certificate has expired (or is not valid yet): issue a new one",
        _HOST_MISMATCH: f"its certificate is not valid for {host!r} (not in its subjectAltName): "
        "connect by a name or address the certificate names, or issue one that names it",
    }
    causes[_IP_MISMATCH] = causes[_HOST_MISMATCH]
    cause = causes.get(code, f"its certificate was not accepted (OpenSSL verification code {code})")
    return f"the TLS handshake with {endpoint} failed: {cause}"


def _alert_advice(endpoint: str, reason: str, settings: LinkSettings) -> str:
    if "CERTIFICATE_REQUIRED" in reason:
        missing = "" if settings.mtls else " (enable_mtls is off: only with it is a certificate sent)"
        cause = (
            f"the server requires a client certificate (mutual TLS){missing}: set "
            "transport/link/tls/connect_certificate, connect_private_key and enable_mtls: true"
        )
    elif any(word in reason for word in _REFUSED_CERTIFICATE):
        cause = (
            "the server refused this client's certificate (not signed by the CA it trusts): use a "
            "client certificate signed by the server's CA"
        )
    else:
        cause = f"the server ended the handshake ({reason})"
    return f"the TLS handshake with {endpoint} failed: {cause}"
