"""The shared Zenoh configuration helper: defaults, file, overrides, and opening with retry."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import pytest
import zenoh

from pdqik.proto.errors import ProtocolError
from pdqik.proto.transport import (
    DEFAULT_ENDPOINT,
    RECONNECT_FACTOR,
    RECONNECT_INIT_MS,
    RECONNECT_MAX_MS,
    ROLES,
    TX_QUEUE_DATA_BATCHES,
    NothingListensError,
    TlsFilesError,
    TransportError,
    TransportOptions,
    add_zenoh_arguments,
    open_from_options,
    open_session,
    options_from_args,
    zenoh_config,
)

from loopback import endpoint, free_port, wait_for


def _get(config, key):
    return json.loads(config.get_json(key))


def test_server_defaults_listen_on_loopback_only_with_multicast_off():
    c = zenoh_config(TransportOptions(role="server"))
    assert _get(c, "mode") == "peer"
    assert _get(c, "scouting/multicast/enabled") is False
    assert _get(c, "listen/endpoints") == [DEFAULT_ENDPOINT]
    assert _get(c, "connect/endpoints") == []


def test_client_defaults_connect_to_loopback_and_listen_nowhere():
    c = zenoh_config(TransportOptions(role="client"))
    assert _get(c, "listen/endpoints") == []
    assert _get(c, "connect/endpoints") == [DEFAULT_ENDPOINT]


def test_flags_override_the_file_and_the_file_overrides_the_defaults(tmp_path):
    path = tmp_path / "z.json5"
    path.write_text(
        '{ // JSON5: comments allowed\n mode: "client",\n'
        ' connect: { endpoints: ["tcp/127.0.0.1:9001"] },\n}\n'
    )
    from_file = zenoh_config(TransportOptions(role="server", config_file=path))
    assert _get(from_file, "mode") == "client"
    assert _get(from_file, "connect/endpoints") == ["tcp/127.0.0.1:9001"]
    assert _get(from_file, "listen/endpoints") == []  # the file named none, and client mode listens nowhere
    assert _get(from_file, "scouting/multicast/enabled") is False
    flagged = zenoh_config(
        TransportOptions(
            role="server",
            config_file=path,
            mode="peer",
            connect=("tcp/127.0.0.1:9002",),
            listen=("tcp/127.0.0.1:9003",),
            multicast_scouting=True,
        )
    )
    assert _get(flagged, "mode") == "peer"
    assert _get(flagged, "connect/endpoints") == ["tcp/127.0.0.1:9002"]
    assert _get(flagged, "listen/endpoints") == ["tcp/127.0.0.1:9003"]
    assert _get(flagged, "scouting/multicast/enabled") is True


def test_a_session_in_client_mode_connects_to_its_router_and_listens_nowhere_by_default():
    for role in ROLES:
        c = zenoh_config(TransportOptions(role=role, mode="client"))
        assert (_get(c, "listen/endpoints"), _get(c, "connect/endpoints")) == ([], [DEFAULT_ENDPOINT])
    routed = zenoh_config(TransportOptions(role="server", mode="router"))
    assert _get(routed, "listen/endpoints") == [DEFAULT_ENDPOINT]


def test_sessions_reconnect_quickly_by_default_and_a_files_own_back_off_wins(tmp_path):
    retry = _get(zenoh_config(TransportOptions(role="client")), "connect/retry")
    assert retry == {
        "period_init_ms": RECONNECT_INIT_MS,
        "period_max_ms": RECONNECT_MAX_MS,
        "period_increase_factor": RECONNECT_FACTOR,
    }
    path = tmp_path / "z.json5"
    path.write_text(
        "{ connect: { retry: { period_init_ms: 2000, period_max_ms: 8000, period_increase_factor: 2 } } }"
    )
    own = _get(zenoh_config(TransportOptions(role="client", config_file=path)), "connect/retry")
    assert own["period_init_ms"] == 2000 and own["period_max_ms"] == 8000


def test_a_tls_file_that_does_not_exist_is_named_before_any_session_opens(tmp_path):
    path = tmp_path / "z.json5"
    missing = tmp_path / "nope" / "ca.pem"
    path.write_text(f'{{ transport: {{ link: {{ tls: {{ root_ca_certificate: "{missing}" }} }} }} }}')
    with pytest.raises(TlsFilesError, match=r"root_ca_certificate '.*nope/ca.pem'.* do not exist; generate"):
        zenoh_config(TransportOptions(role="client", config_file=path))


def test_the_data_transmit_queue_is_deeper_by_default_and_a_files_own_depth_wins(tmp_path):
    key = "transport/link/tx/queue/size/data"
    assert _get(zenoh_config(TransportOptions(role="client")), key) == TX_QUEUE_DATA_BATCHES
    path = tmp_path / "z.json5"
    path.write_text("{ transport: { link: { tx: { queue: { size: { data: 5 } } } } } }")
    assert _get(zenoh_config(TransportOptions(role="client", config_file=path)), key) == 5


def test_command_line_arguments_map_onto_the_options():
    parser = argparse.ArgumentParser()
    add_zenoh_arguments(parser)
    args = parser.parse_args(
        [
            "--mode",
            "client",
            "--connect",
            "tcp/127.0.0.1:1",
            "--connect",
            "tcp/127.0.0.1:2",
            "--listen",
            "tcp/127.0.0.1:3",
        ]
    )
    o = options_from_args(args, role="client")
    assert (o.mode, o.connect, o.listen, o.multicast_scouting) == (
        "client",
        ("tcp/127.0.0.1:1", "tcp/127.0.0.1:2"),
        ("tcp/127.0.0.1:3",),
        False,
    )


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"role": "router"}, "role 'router'"),
        ({"mode": "mesh"}, "mode 'mesh'"),
        ({"listen": ("127.0.0.1:7447",)}, "'127.0.0.1:7447' is not a Zenoh locator"),
    ],
)
def test_bad_options_are_refused_with_what_to_do(kwargs, match):
    with pytest.raises(TransportError, match=match):
        TransportOptions(**kwargs)


def test_a_missing_or_invalid_file_is_refused(tmp_path):
    with pytest.raises(TransportError, match="does not exist"):
        zenoh_config(TransportOptions(config_file=tmp_path / "nope.json5"))
    bad = tmp_path / "bad.json5"
    bad.write_text("{ mode: ")
    with pytest.raises(TransportError, match="not valid") as info:
        zenoh_config(TransportOptions(config_file=bad))
    assert isinstance(info.value, ProtocolError)


def test_a_client_mode_session_with_nothing_listening_fails_after_its_retries():
    port = free_port()
    options = TransportOptions(role="client", mode="client", connect=(endpoint(port),))
    t0 = time.monotonic()
    with pytest.raises(
        NothingListensError, match=f"nothing listens on 127.0.0.1:{port} \\(connection refused\\)"
    ):
        open_from_options(options, timeout_s=0.3)
    assert 0.3 <= time.monotonic() - t0 < 5.0


def test_a_client_started_before_its_server_connects_once_the_server_listens():
    port = free_port()
    code = (
        "import time, zenoh\n"
        "from pdqik.proto.transport import TransportOptions, open_from_options\n"
        f"s = open_from_options(TransportOptions(listen=('{endpoint(port)}',)))\n"
        "time.sleep(1.5)\ns.close()\n"
    )
    options = TransportOptions(role="client", mode="client", connect=(endpoint(port),))
    server = subprocess.Popen([sys.executable, "-c", code])
    try:
        session = open_session(zenoh_config(options), timeout_s=10.0)  # races the server start
        with session:
            assert wait_for(lambda: session.info.peers_zid() or session.info.routers_zid(), 5.0)
    finally:
        server.kill()
        server.wait(timeout=10)


def test_two_sessions_on_explicit_loopback_endpoints_exchange_a_message():
    port = free_port()
    with (
        open_from_options(TransportOptions(listen=(endpoint(port),))) as server,
        open_from_options(TransportOptions(role="client", connect=(endpoint(port),))) as client,
    ):
        sub = server.declare_subscriber("pdq/test/x", zenoh.handlers.FifoChannel(8))
        pub = client.declare_publisher("pdq/test/x")
        got = None
        for _ in range(200):  # the route may take a moment to appear
            pub.put(b"hello")
            got = wait_for(sub.try_recv, 0.02)
            if got is not None:
                break
        assert got is not None and got.payload.to_bytes() == b"hello"
