"""The shared Zenoh configuration helper: defaults, file, overrides, and opening with retry."""

from __future__ import annotations

import argparse
import fnmatch
import json
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest
import zenoh

from pdqik.proto.errors import ProtocolError
from pdqik.proto.transport import (
    DEFAULT_ENDPOINT,
    DEFAULT_OPEN_TIMEOUT_S,
    PROJECT_CONFIG_FILES,
    RECONNECT_FACTOR,
    RECONNECT_INIT_MS,
    RECONNECT_MAX_MS,
    ROLES,
    SERVER_MAX_MESSAGE_BYTES,
    TX_QUEUE_DATA_BATCHES,
    ListenError,
    NothingListensError,
    TlsFilesError,
    TransportError,
    TransportOptions,
    add_zenoh_arguments,
    endpoint_lines,
    open_from_options,
    open_session,
    options_from_args,
    project_settings,
    zenoh_config,
)

from loopback import endpoint, free_port, wait_for


def _get(config, key):
    return json.loads(config.get_json(key))


def _file(tmp_path, text: str):
    path = tmp_path / "z.json5"
    path.write_text(text)
    return path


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
    path = _file(
        tmp_path,
        '{ // JSON5: comments allowed\n mode: "client",\n'
        ' connect: { endpoints: ["tcp/127.0.0.1:9001"] },\n}\n',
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


def test_the_start_up_lines_name_every_endpoint_a_session_listens_on_or_connects_to(tmp_path):
    server = zenoh_config(TransportOptions(role="server", listen=("tcp/127.0.0.1:7001", "tcp/[::1]:7001")))
    assert endpoint_lines(server) == ["listening on tcp/127.0.0.1:7001", "listening on tcp/[::1]:7001"]
    routed = zenoh_config(TransportOptions(role="server", mode="client", connect=("tls/127.0.0.1:7447",)))
    assert endpoint_lines(routed) == ["connecting to tls/127.0.0.1:7447"]
    per_mode = _file(
        tmp_path,
        '{ mode: "peer", listen: { endpoints: { peer: ["tcp/127.0.0.1:7002"], '
        'router: ["tcp/127.0.0.1:7003"] } } }',
    )
    assert endpoint_lines(zenoh_config(TransportOptions(config_file=per_mode))) == [
        "listening on tcp/127.0.0.1:7002"
    ]


def test_sessions_reconnect_quickly_by_default_and_a_files_own_back_off_wins(tmp_path):
    for role in ROLES:
        retry = _get(zenoh_config(TransportOptions(role=role)), "connect/retry")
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


REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("role", ["server", "client"])
def test_the_shipped_file_alone_gives_an_outside_program_the_projects_settings(role):
    plain = zenoh.Config.from_file(str(PROJECT_CONFIG_FILES[role]))  # as a client of your own loads it
    assert _get(plain, "mode") == "peer"
    assert _get(plain, "scouting/multicast/enabled") is False
    assert _get(plain, "transport/link/tx/queue/size/data") == TX_QUEUE_DATA_BATCHES == 16
    ours = zenoh_config(TransportOptions(role=role))
    for key, value in project_settings(role):
        assert _get(ours, key) == _get(plain, key) == json.loads(value), key


def test_the_server_file_caps_received_messages_and_the_client_file_connects_to_it():
    server = zenoh.Config.from_file(str(PROJECT_CONFIG_FILES["server"]))
    client = zenoh.Config.from_file(str(PROJECT_CONFIG_FILES["client"]))
    assert _get(server, "transport/link/rx/max_message_size") == SERVER_MAX_MESSAGE_BYTES == 65536
    assert _get(server, "listen/endpoints") == [DEFAULT_ENDPOINT] == _get(client, "connect/endpoints")
    assert _get(client, "listen/endpoints") == []
    keys = {key for key, _ in project_settings("client")}
    assert "transport/link/rx/max_message_size" not in keys  # a client takes Zenoh's default


def test_a_file_of_your_own_keeps_its_settings_and_takes_the_rest_from_the_projects(tmp_path):
    own = '{ listen: { endpoints: ["tcp/127.0.0.1:9004"] }, transport: { link: { rx: { max_message_size: 4096'
    own += " } } } }"
    c = zenoh_config(TransportOptions(role="server", config_file=_file(tmp_path, own)))
    assert _get(c, "listen/endpoints") == ["tcp/127.0.0.1:9004"]
    assert _get(c, "transport/link/rx/max_message_size") == 4096
    assert _get(c, "transport/link/tx/queue/size/data") == TX_QUEUE_DATA_BATCHES
    assert _get(c, "mode") == "peer"


def test_the_project_files_are_installed_with_the_package():
    config = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
    patterns = config["tool"]["setuptools"]["package-data"]["pdqik.proto"]
    for path in PROJECT_CONFIG_FILES.values():
        assert path.parent == REPO / "proto" and path.is_file()
        assert any(fnmatch.fnmatch(path.name, p) for p in patterns), path.name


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
    # retried for its 0.3 s, not for the 10 s default (a stall of the machine only adds to it)
    assert 0.3 <= time.monotonic() - t0 < DEFAULT_OPEN_TIMEOUT_S


def test_a_listen_endpoint_in_use_is_a_named_error_at_once_without_retrying():
    port = free_port()
    with open_from_options(TransportOptions(listen=(endpoint(port),))):
        t0 = time.monotonic()
        with pytest.raises(
            ListenError, match=f"cannot listen on tcp/127.0.0.1:{port}: the address is in use"
        ):
            open_from_options(TransportOptions(listen=(endpoint(port),)), timeout_s=120.0)
        # at once, not after the 120 s of retries meant for a missing server (a quiet machine
        # takes milliseconds; a loaded one's stalls stay far from 120 s)
        assert time.monotonic() - t0 < 60.0


def test_a_client_started_before_its_server_connects_once_the_server_listens():
    port = free_port()
    code = (
        "import time, zenoh\n"
        "from pdqik.proto.transport import TransportOptions, open_from_options\n"
        f"s = open_from_options(TransportOptions(listen=('{endpoint(port)}',)))\n"
        "import sys; sys.stdin.read()\ns.close()\n"  # listens until the test closes its stdin
    )
    options = TransportOptions(role="client", mode="client", connect=(endpoint(port),))
    server = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE)
    try:
        # races the server's start (its imports take seconds on a loaded machine)
        session = open_session(zenoh_config(options), timeout_s=120.0)
        with session:
            assert wait_for(lambda: session.info.peers_zid() or session.info.routers_zid(), 30.0)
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
