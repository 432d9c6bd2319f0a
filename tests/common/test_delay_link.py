"""The delaying TCP forwarder: every chunk delayed and in order, the connection lost on demand, one
direction stalled, only loopback targets. Plain sockets against an echo server; the Zenoh sessions
through it are in test_delay_link_zenoh.py, its shape and flags in test_link_shape.py."""

from __future__ import annotations

import socket
import time

import pytest

from pdqik.common.delay_link import DelayLink
from pdqik.common.link_shape import Direction, LinkError

from link import EchoServer, client_socket, receive_exactly
from loopback import wait_for


@pytest.fixture()
def echo():
    with EchoServer() as server:
        yield server


def test_every_chunk_comes_back_no_sooner_than_both_delays_and_in_order(echo, delay_link):
    link = delay_link(echo.endpoint, delay_ms=20.0, jitter_ms=10.0, seed=7)
    with client_socket(link) as sock:
        sent = b""
        for i in range(40):  # numbered chunks: a reordering would show in the bytes
            chunk = f"<{i:03d}>".encode()
            t0 = time.monotonic_ns()
            sock.sendall(chunk)
            assert receive_exactly(sock, len(chunk)) == chunk
            # never early: at least D - J in each direction, however fast the machine
            assert time.monotonic_ns() - t0 >= 2 * 10_000_000
            sent += chunk
        burst = b"".join(f"[{i:04d}]".encode() for i in range(500))
        for k in range(0, len(burst), 7):  # small sends, each drawn its own delay
            sock.sendall(burst[k : k + 7])
        assert receive_exactly(sock, len(burst)) == burst
    # a chunk is counted once its send returned: the echo may read it a moment before
    assert wait_for(lambda: link.stats()["down"]["bytes"] == len(sent) + len(burst), 5.0)
    stats = link.stats()
    assert stats["up"]["bytes"] == len(sent) + len(burst) == echo.received
    for direction in ("up", "down"):
        delay = stats[direction]["delay_ms"]
        assert delay["p50"] >= 10.0 and delay["mean"] >= 10.0 and stats[direction]["chunks"] >= 40


def test_a_link_without_delay_forwards_a_megabyte_both_ways_through_a_small_hold_back(echo, delay_link):
    link = delay_link(echo.endpoint, max_pending_bytes=16 << 10)
    payload = bytes(range(256)) * 4096
    with client_socket(link, timeout_s=30.0) as sock:
        sock.sendall(payload[: 1 << 16])  # less than the socket buffers: no deadlock with the echo
        assert receive_exactly(sock, 1 << 16) == payload[: 1 << 16]
        for k in range(1 << 16, len(payload), 1 << 16):
            sock.sendall(payload[k : k + (1 << 16)])
            assert receive_exactly(sock, 1 << 16) == payload[k : k + (1 << 16)]
    # a chunk is counted once its send returned: we may read it a moment before
    assert wait_for(lambda: link.stats()["down"]["bytes"] == len(payload), 5.0), link.stats()["down"]


def test_a_cut_closes_both_sides_and_the_link_accepts_the_next_connection(echo, delay_link):
    link = delay_link(echo.endpoint)
    with client_socket(link) as sock:
        sock.sendall(b"hello")
        assert receive_exactly(sock, 5) == b"hello"
        assert link.connections() == 1
        assert link.cut() == 1
        assert sock.recv(16) == b""  # our side: closed
        assert wait_for(lambda: echo.closed == 1, 5.0)  # the target's side: closed too
    with client_socket(link) as again:
        again.sendall(b"again")
        assert receive_exactly(again, 5) == b"again"
    stats = link.stats()
    assert stats["cuts"] == 1 and stats["accepted"] == 2


def test_periodic_cuts_close_a_connection_that_stays_open(echo, delay_link):
    link = delay_link(echo.endpoint, cut_every_s=0.2)
    with client_socket(link, timeout_s=10.0) as sock:
        assert sock.recv(16) == b""  # closed by the link within a cut period (bounded by the timeout)
    assert link.stats()["cuts"] >= 1


def test_a_stalled_direction_delivers_nothing_until_it_is_resumed(echo, delay_link):
    link = delay_link(echo.endpoint)
    link.stall(Direction.DOWN)
    with client_socket(link, timeout_s=0.3) as sock:
        sock.sendall(b"ping")
        assert wait_for(lambda: echo.received == 4, 5.0)  # up flows: the target got it and echoed
        with pytest.raises(TimeoutError):
            sock.recv(16)  # but nothing is read from the target while down is stalled
        link.resume(Direction.DOWN)
        sock.settimeout(5.0)
        assert receive_exactly(sock, 4) == b"ping"


def test_a_target_that_refuses_closes_the_accepted_connection(delay_link):
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]  # bound but not listening: connecting is refused
        link = delay_link(f"tcp/127.0.0.1:{port}")
        with client_socket(link) as sock:
            assert sock.recv(16) == b""
    assert link.stats()["refused"] == 1


def test_the_endpoint_keeps_the_protocol_and_host_of_the_target():
    with DelayLink("tls/localhost:7447") as link:
        assert link.endpoint == f"tls/localhost:{link.port}"


def test_a_target_beyond_loopback_is_refused_by_name():
    with pytest.raises(LinkError, match=r"forwards only to a loopback TCP or TLS endpoint"):
        DelayLink("tcp/10.0.0.5:7447")
