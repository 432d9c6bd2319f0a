"""pdq-router as a process: sessions in client mode reach each other through it, it stops
cleanly on SIGTERM, is killed and restarted on its port, and its failures are exit code 1."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest
import zenoh

from pdqik.proto.router_process import RouterProcess, RouterStartError
from pdqik.proto.transport import TransportOptions, open_from_options

from loopback import endpoint, free_port, wait_for

pytestmark = pytest.mark.system

#: How long the sessions get to reconnect to a restarted router, s (far beyond the 250 ms back-off).
RECONNECT_PATIENCE_S = 60.0


def _client(ep: str) -> zenoh.Session:
    return open_from_options(TransportOptions(role="client", mode="client", connect=(ep,)))


def _delivered(router_ep: str, key: str = "pdq/test/x") -> bool:
    """A put by one client-mode session reaches another's subscriber through the router."""
    with _client(router_ep) as a, _client(router_ep) as b:
        sub = b.declare_subscriber(key, zenoh.handlers.FifoChannel(64))
        pub = a.declare_publisher(key)
        deadline = time.monotonic() + RECONNECT_PATIENCE_S
        for _ in range(100_000):  # the subscriber's route may take a moment to reach the publisher
            pub.put(b"hello")
            if wait_for(sub.try_recv, 0.02):
                return True
            if time.monotonic() >= deadline:
                break
        return False


def test_two_client_mode_sessions_talk_through_the_router_and_it_stops_cleanly(tmp_path):
    ep = endpoint(free_port())
    router = RouterProcess(ep, tmp_path / "router.log")
    router.wait_ready()
    assert _delivered(ep)
    assert router.stop() == 0
    assert "pdq-router: stopped" in router.log()


def test_sessions_reconnect_by_themselves_to_a_router_killed_and_restarted(tmp_path):
    ep = endpoint(free_port())
    with RouterProcess(ep, tmp_path / "router.log") as router, _client(ep) as a:
        router.wait_ready()
        b = _client(ep)
        sub = b.declare_subscriber("pdq/test/y", zenoh.handlers.FifoChannel(1024))
        pub = a.declare_publisher("pdq/test/y")
        router.kill()
        router.restart()
        ready_ns = router.wait_ready()
        got = None
        deadline = time.monotonic() + RECONNECT_PATIENCE_S
        for _ in range(1_000_000):  # bounded in count and time
            pub.put(b"again")
            got = sub.try_recv()
            if got is not None or time.monotonic() >= deadline:
                break
            time.sleep(0.001)
        reconnect_ms = (time.monotonic_ns() - ready_ns) / 1e6
        b.close()
    # ~50 ms on a quiet machine (the 50-250 ms back-off); without reconnection: never
    print(f"router restarted: first message through it {reconnect_ms:.0f} ms after it was ready")
    assert got is not None, f"no message through the restarted router in {RECONNECT_PATIENCE_S:g} s"


def test_a_second_router_on_a_taken_port_fails_with_exit_code_1(tmp_path):
    ep = endpoint(free_port())
    with RouterProcess(ep, tmp_path / "first.log") as first:
        first.wait_ready()
        second = RouterProcess(ep, tmp_path / "second.log")
        with pytest.raises(RouterStartError, match=r"did not say 'pdq-router: routing'"):
            second.wait_ready(timeout_s=20.0)
        assert second.proc.wait(timeout=RECONNECT_PATIENCE_S) == 1
        assert "pdq-router ERROR cannot listen on" in second.log() and "the address is in use" in second.log()


def test_the_router_is_a_script_with_help():
    out = subprocess.run(
        [sys.executable, "-m", "pdqik.proto.router", "--help"],
        check=False,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0 and "--zenoh-config" in out.stdout and "zenohd" in out.stdout
