"""A network link in the tests: DelayLink (pdqik.common.delay_link) on free loopback ports, and a
plain TCP echo server to forward to.

    with delayed(endpoint(port), delay_ms=10.0, jitter_ms=2.0, seed=1) as link:
        session = connect_through(link)          # a Zenoh session in client mode, through the link

The ``delay_link`` fixture of tests/conftest.py hands out links like this one and closes them.
"""

from __future__ import annotations

import contextlib
import socket
import threading
from collections.abc import Iterator

import zenoh

from pdqik.common.delay_link import DelayLink
from pdqik.common.link_shape import LinkShape
from pdqik.proto.transport import TransportOptions, open_from_options


@contextlib.contextmanager
def delayed(target: str, **shape) -> Iterator[DelayLink]:
    """A DelayLink to ``target`` (a loopback endpoint) of the given shape, closed at the end."""
    link = DelayLink(target, LinkShape(**shape))
    try:
        yield link
    finally:
        link.close()


def connect_through(link: DelayLink, mode: str = "client") -> zenoh.Session:
    """A Zenoh session connected to ``link.endpoint`` (multicast scouting off); close it."""
    return open_from_options(TransportOptions(role="client", mode=mode, connect=(link.endpoint,)))


class EchoServer:
    """A TCP server on a free loopback port that sends back what it reads, one thread per
    connection (context manager).

    Attributes:
        port: Its port.
        received: Bytes read on every connection so far.
        closed: Connections whose other side closed.
    """

    def __init__(self) -> None:
        self._listener = socket.create_server(("127.0.0.1", 0))
        self._listener.settimeout(0.1)
        self.port = self._listener.getsockname()[1]
        self.received = self.closed = 0
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=self._accept, daemon=True)]
        self._threads[0].start()

    @property
    def endpoint(self) -> str:
        """tcp/127.0.0.1:<port>."""
        return f"tcp/127.0.0.1:{self.port}"

    def _accept(self) -> None:
        while not self._stop.is_set():
            try:
                conn, _ = self._listener.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            t = threading.Thread(target=self._echo, args=(conn,), daemon=True)
            self._threads.append(t)
            t.start()

    def _echo(self, conn: socket.socket) -> None:
        conn.settimeout(0.1)
        with conn:
            while not self._stop.is_set():
                try:
                    data = conn.recv(65536)
                except TimeoutError:
                    continue
                except OSError:
                    break
                if not data:
                    break
                self.received += len(data)
                with contextlib.suppress(OSError):
                    conn.sendall(data)
        self.closed += 1

    def close(self) -> None:
        """Stops accepting and ends every connection."""
        self._stop.set()
        self._listener.close()
        for t in self._threads:
            t.join(2.0)

    def __enter__(self) -> EchoServer:
        return self

    def __exit__(self, *_exc) -> None:
        self.close()


def client_socket(link: DelayLink, timeout_s: float = 5.0) -> socket.socket:
    """A plain TCP connection to the link (TCP_NODELAY, ``timeout_s`` on every call)."""
    sock = socket.create_connection(("127.0.0.1", link.port), timeout=timeout_s)
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return sock


def receive_exactly(sock: socket.socket, size: int, attempts: int = 100_000) -> bytes:
    """``size`` bytes from ``sock`` (bounded in calls; its timeout bounds each)."""
    out = bytearray()
    for _ in range(attempts):
        if len(out) >= size:
            break
        chunk = sock.recv(size - len(out))
        if not chunk:
            break
        out += chunk
    return bytes(out)
