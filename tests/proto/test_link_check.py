"""Why a link does not come up: each cause probed against a real Zenoh listener on loopback."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
import zenoh

from pdqik.proto import link_check
from pdqik.proto.link_check import LinkSettings, diagnose, probe, split_endpoint
from pdqik.proto.transport import (
    NothingListensError,
    SessionRefusedError,
    TlsHandshakeError,
    TransportOptions,
    open_from_options,
    zenoh_config,
)

from certs import make_certs, self_signed
from loopback import free_port

TLS = "transport/link/tls/"


@pytest.fixture(scope="module")
def pki(tmp_path_factory) -> dict[str, Path]:
    """Our CA with its leaves, another CA's leaf, a self-signed one, one for another name."""
    root = tmp_path_factory.mktemp("pki")
    ours = make_certs(root / "ours", "router", "operator")
    make_certs(ours, "elsewhere", san="DNS:elsewhere.example")
    other = make_certs(root / "other", "stranger")
    cert, key = self_signed(root / "self", "selfie")
    return {"ours": ours, "other": other, "self_cert": cert, "self_key": key}


def _listener(port: int, cert: Path, key: Path, ca: Path, *, mtls: bool = False, extra=None):
    config = zenoh.Config()
    values = {
        "mode": "router",
        "scouting/multicast/enabled": False,
        "listen/endpoints": [f"tls/127.0.0.1:{port}"],
        TLS + "root_ca_certificate": str(ca),
        TLS + "listen_certificate": str(cert),
        TLS + "listen_private_key": str(key),
        TLS + "enable_mtls": mtls,
        **(extra or {}),
    }
    for k, v in values.items():
        config.insert_json5(k, json.dumps(v))
    return zenoh.open(config)


def _client_options(config: Path, port: int) -> TransportOptions:
    return TransportOptions(
        role="client", mode="client", config_file=config, connect=(f"tls/127.0.0.1:{port}",)
    )


def _ours(pki, name: str) -> tuple[Path, Path]:
    return pki["ours"] / f"{name}.pem", pki["ours"] / f"{name}.key"


def _settings(pki, ca: Path | None = None, leaf: str | None = None, **kw) -> LinkSettings:
    cert, key = _ours(pki, leaf) if leaf else (None, None)
    return LinkSettings(
        root_ca=str(ca or pki["ours"] / "ca.pem"),
        certificate=str(cert) if cert else None,
        private_key=str(key) if key else None,
        mtls=leaf is not None,
        **kw,
    )


@pytest.mark.parametrize(
    "endpoint, parts",
    [
        ("tcp/127.0.0.1:7447", ("tcp", "127.0.0.1", 7447)),
        ("tls/localhost:7447#iface=lo", ("tls", "localhost", 7447)),
        ("tcp/[::1]:7447", ("tcp", "::1", 7447)),
        ("unixsock-stream/tmp/sock", None),
    ],
)
def test_endpoints_split_into_protocol_host_and_port(endpoint, parts):
    assert split_endpoint(endpoint) == parts


def test_nothing_listening_is_told_as_a_refused_connection():
    port = free_port()
    problem = probe(f"tcp/127.0.0.1:{port}", LinkSettings())
    assert problem is not None and problem.kind == link_check.NOTHING_LISTENS
    assert f"nothing listens on 127.0.0.1:{port} (connection refused)" in problem.message


def test_a_good_tls_link_with_mutual_tls_has_no_problem_by_address_and_by_name(pki):
    port = free_port()
    cert, key = _ours(pki, "router")
    with _listener(port, cert, key, pki["ours"] / "ca.pem", mtls=True):
        for host in ("127.0.0.1", "localhost"):
            assert probe(f"tls/{host}:{port}", _settings(pki, leaf="operator")) is None


@pytest.mark.parametrize(
    "case, match",
    [
        ("unknown CA", r"not signed by the CA in .*other/ca.pem \(unknown CA\)"),
        ("other name", r"not valid for '127.0.0.1' \(not in its subjectAltName\)"),
        ("self-signed", r"self-signed certificate, which Zenoh refuses"),
    ],
)
def test_a_server_certificate_that_fails_is_named_with_what_to_do(pki, case, match):
    port = free_port()
    ca, settings_ca = pki["ours"] / "ca.pem", None
    cert, key = _ours(pki, "router")
    if case == "unknown CA":
        settings_ca = pki["other"] / "ca.pem"
    elif case == "other name":
        cert, key = _ours(pki, "elsewhere")
    else:
        cert, key = pki["self_cert"], pki["self_key"]
        settings_ca = cert  # trusted as its own CA: Python accepts it, Zenoh does not
    with _listener(port, cert, key, ca):
        problem = probe(f"tls/127.0.0.1:{port}", _settings(pki, ca=settings_ca))
    assert problem is not None and problem.kind == link_check.TLS_FAILED
    assert problem.message.startswith(f"the TLS handshake with tls/127.0.0.1:{port} failed")
    assert re.search(match, problem.message), problem.message


def test_mutual_tls_without_a_client_certificate_or_with_another_cas_is_named(pki):
    port = free_port()
    cert, key = _ours(pki, "router")
    with _listener(port, cert, key, pki["ours"] / "ca.pem", mtls=True):
        bare = probe(f"tls/127.0.0.1:{port}", _settings(pki))
        stranger = LinkSettings(
            root_ca=str(pki["ours"] / "ca.pem"),
            certificate=str(pki["other"] / "stranger.pem"),
            private_key=str(pki["other"] / "stranger.key"),
            mtls=True,
        )
        refused = probe(f"tls/127.0.0.1:{port}", stranger)
    assert (
        bare is not None and "requires a client certificate (mutual TLS) (enable_mtls is off" in bare.message
    )
    assert refused is not None and "refused this client's certificate" in refused.message


def test_tcp_to_a_tls_listener_and_tls_to_a_tcp_listener_are_told_apart(pki):
    port = free_port()
    cert, key = _ours(pki, "router")
    with _listener(port, cert, key, pki["ours"] / "ca.pem"):
        problem = probe(f"tcp/127.0.0.1:{port}", LinkSettings())
    assert (
        problem is not None and f"speaks TLS, but the endpoint is 'tcp/127.0.0.1:{port}'" in problem.message
    )
    with open_from_options(TransportOptions(role="server", listen=(f"tcp/127.0.0.1:{port}",))):
        problem = probe(f"tls/127.0.0.1:{port}", _settings(pki), timeout_s=0.3)
    assert problem is not None and "got no TLS answer" in problem.message


def test_a_client_mode_session_raises_the_named_tls_error_at_once(pki, tmp_path):
    port = free_port()
    cert, key = _ours(pki, "router")
    config = tmp_path / "client.json5"
    config.write_text(
        f'{{ transport: {{ link: {{ tls: {{ root_ca_certificate: "{pki["other"] / "ca.pem"}" }} }} }} }}'
    )
    options = TransportOptions(
        role="client", mode="client", config_file=config, connect=(f"tls/127.0.0.1:{port}",)
    )
    with (
        _listener(port, cert, key, pki["ours"] / "ca.pem"),
        pytest.raises(TlsHandshakeError, match="unknown CA"),
    ):
        open_from_options(options, timeout_s=5.0)
    with pytest.raises(NothingListensError, match="connection refused"):
        open_from_options(options, timeout_s=0.2)


def test_a_wrong_password_is_told_as_a_refused_session(pki, tmp_path):
    port = free_port()
    passwords = tmp_path / "passwords.txt"
    passwords.write_text("operator:right\n")
    cert, key = _ours(pki, "router")
    extra = {"transport/auth/usrpwd/dictionary_file": str(passwords)}
    config = tmp_path / "client.json5"
    ca = pki["ours"] / "ca.pem"
    config.write_text(
        f'{{ transport: {{ link: {{ tls: {{ root_ca_certificate: "{ca}" }} }},'
        ' auth: { usrpwd: { user: "operator", password: "wrong" } } } }'
    )
    options = TransportOptions(
        role="client", mode="client", config_file=config, connect=(f"tls/127.0.0.1:{port}",)
    )
    with _listener(port, cert, key, ca, extra=extra):
        assert diagnose(zenoh_config(options)) is None  # the link itself comes up
        with pytest.raises(SessionRefusedError, match=r"user/password of user 'operator' was not accepted"):
            open_from_options(options, timeout_s=5.0)
