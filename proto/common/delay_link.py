"""A network link in the suite: a TCP forwarder on loopback that delays every chunk by D ms ± J ms
in each direction (this machine's kernel has no netem), loses the connection on demand, and can
stop reading one direction (a stuck peer).

    with DelayLink("tcp/127.0.0.1:7447", LinkShape(delay_ms=10.0, jitter_ms=2.0)) as link:
        ...  # connect to link.endpoint (tcp/127.0.0.1:<its own free port>) instead of 7447

Every connection accepted on the link's port is forwarded to the target over a connection of its
own. In each direction a reader thread takes chunks as the kernel hands them over and stamps
them; a writer thread delivers each one after its delay, drawn uniformly in
[D - J, D + J] (at least 0, seeded), but never before the chunk before it: a TCP stream keeps its
order, so a chunk drawn shorter than its predecessor's waits for it: when chunks come faster
than the jitter, the delivered delay is a little above D on average and its spread a little below
J (at 1 kHz, 25 ms ± 5 ms gives a mean of about 27 ms, a standard deviation of about 3 ms). The
measured one-way delay of every chunk (read to delivered, ms) is what ``stats()`` reports.

* ``cut()`` closes both sides of every current connection at once (what is in flight is lost),
  ``LinkShape.cut_every_s`` does so periodically; the link keeps accepting, so a Zenoh session
  reconnects through it.
* ``stall(Direction.DOWN)`` stops reading from the target: the target's writes pile up in the
  kernel's buffers and then block or fill its own queues, as with a peer that stopped reading its
  socket; ``resume`` reads on. ``LinkShape.receive_buffer_bytes`` makes those kernel buffers
  small, so that a stall is felt within a second.

Only loopback targets are forwarded (127.x.x.x or localhost), and the link listens on 127.0.0.1.
Its shape, its directions and its command-line flags are in link_shape.py. Standard library only
(and pdqik.common's statistics): a client-only install has it.
"""

from __future__ import annotations

import contextlib
import math
import random
import socket
import threading
import time
from collections import deque

from pdqik.common.link_shape import Direction, LinkShape, loopback_address
from pdqik.common.statistics import LatencyHistogram

#: Bytes read from a socket at a time (one chunk at most).
CHUNK_BYTES = 65536
#: The longest a thread of the link waits before it looks at its stop flag again, s.
_POLL_S = 0.1
#: How long connecting to the target may take, s.
CONNECT_TIMEOUT_S = 5.0
_EOF = b""


class _DirectionStats:
    """Counts and measured one-way delays of one direction over every connection (thread-safe)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._delays = LatencyHistogram()
        self.chunks = self.bytes = 0
        self._sum_ms = self._sum_sq_ms = 0.0

    def record(self, delay_ns: int, size: int) -> None:
        ms = delay_ns / 1e6
        with self._lock:
            self._delays.record_ns(delay_ns)
            self.chunks += 1
            self.bytes += size
            self._sum_ms += ms
            self._sum_sq_ms += ms * ms

    def as_dict(self) -> dict:
        with self._lock:
            n = self.chunks
            mean = self._sum_ms / n if n else None
            var = max(0.0, self._sum_sq_ms / n - mean * mean) if mean is not None else None
            p = self._delays.percentiles()
        ms = {k: (v / 1000.0 if v is not None else None) for k, v in p.as_dict().items() if k != "count"}
        return {
            "chunks": n,
            "bytes": self.bytes,
            "delay_ms": {"mean": mean, "std": math.sqrt(var) if var is not None else None, **ms},
        }


class _Flow:
    """One direction of one connection: a reader that stamps chunks, a writer that delivers them."""

    def __init__(self, conn: _Connection, src: socket.socket, dst: socket.socket, direction: Direction):
        self.conn, self.src, self.dst, self.direction = conn, src, dst, direction
        link = conn.link
        self._delay_ns = round(link.shape.delay_ms * 1e6)
        self._jitter_ns = round(link.shape.jitter_ms * 1e6)
        seed = link.shape.seed
        self._rng = random.Random(None if seed is None else f"{seed}/{conn.index}/{direction.value}")
        self._reading = link._reading[direction]
        self._stats = link._stats[direction]
        self._max_pending = link.shape.max_pending_bytes
        self._queue: deque[tuple[int, int, bytes]] = deque()  # (due ns, read ns, chunk)
        self._pending = 0
        self._last_due = 0
        self._cond = threading.Condition()
        name = f"pdq-link-{conn.index}-{direction.value}"
        self.threads = (
            threading.Thread(target=self._read, name=name + "-read", daemon=True),
            threading.Thread(target=self._write, name=name + "-write", daemon=True),
        )

    def start(self) -> None:
        for t in self.threads:
            t.start()

    def wake(self) -> None:
        with self._cond:
            self._cond.notify_all()

    def _draw_ns(self) -> int:
        if self._jitter_ns == 0:
            return self._delay_ns
        d, j = self._delay_ns, self._jitter_ns
        return max(0, round(self._rng.uniform(d - j, d + j)))

    def _read(self) -> None:
        conn = self.conn
        while not conn.closed:
            if not self._reading.wait(_POLL_S):  # stalled: leave the bytes in the kernel
                continue
            with self._cond:
                if self._pending >= self._max_pending:
                    self._cond.wait(_POLL_S)
                    continue
            try:
                data = self.src.recv(CHUNK_BYTES)
            except OSError:
                data = _EOF
            now = time.monotonic_ns()
            due = self._last_due = max(now + self._draw_ns(), self._last_due)  # order kept
            with self._cond:
                self._queue.append((due, now, data))
                self._pending += len(data)
                self._cond.notify_all()
            if not data:
                return

    def _write(self) -> None:
        conn = self.conn
        while not conn.closed:
            with self._cond:
                if not self._queue:
                    self._cond.wait(_POLL_S)
                    continue
                due, read_ns, data = self._queue[0]
            wait_ns = due - time.monotonic_ns()
            if wait_ns > 0:
                time.sleep(min(wait_ns / 1e9, _POLL_S))
                continue
            if not data:  # the other side closed: what was in flight is delivered, close both
                conn.close()
                return
            try:
                self.dst.sendall(data)
            except OSError:
                conn.close()
                return
            self._stats.record(time.monotonic_ns() - read_ns, len(data))
            with self._cond:
                self._queue.popleft()
                self._pending -= len(data)
                self._cond.notify_all()


class _Connection:
    """One accepted connection and its own connection to the target."""

    def __init__(self, link: DelayLink, index: int, client: socket.socket, target: socket.socket) -> None:
        self.link, self.index = link, index
        self.client, self.target = client, target
        self.closed = False
        self._lock = threading.Lock()
        self.flows = (_Flow(self, client, target, Direction.UP), _Flow(self, target, client, Direction.DOWN))
        for flow in self.flows:
            flow.start()

    def close(self) -> None:
        """Closes both sides (idempotent); the threads end within _POLL_S."""
        with self._lock:
            if self.closed:
                return
            self.closed = True
        for sock in (self.client, self.target):
            with contextlib.suppress(OSError):
                sock.shutdown(socket.SHUT_RDWR)
            sock.close()
        for flow in self.flows:
            flow.wake()

    def join(self, timeout_s: float) -> None:
        for flow in self.flows:
            for t in flow.threads:
                if t is not threading.current_thread():
                    t.join(timeout_s)


class DelayLink:
    """A delaying TCP forwarder from a free port on 127.0.0.1 to ``target`` (context manager).

    Args:
        target: The loopback endpoint to forward to, e.g. "tcp/127.0.0.1:7447" (tls/ too: the
            link forwards bytes).
        shape: Delay, jitter, cuts, buffers.
        port: The port to listen on (0: a free one).

    Attributes:
        endpoint: Where to connect instead of the target (its protocol and host, the link's port).
        port: The link's port.
    """

    def __init__(self, target: str, shape: LinkShape | None = None, port: int = 0) -> None:
        proto, host, self._target_port = loopback_address(target)
        self.target = target
        self.shape = shape or LinkShape()
        self._reading = {d: threading.Event() for d in Direction}
        for event in self._reading.values():
            event.set()
        self._stats = {d: _DirectionStats() for d in Direction}
        self._connections: list[_Connection] = []
        self._lock = threading.Lock()
        self._closed = threading.Event()
        self.accepted = self.refused = self.cuts = 0
        self._listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._socket_options(self._listener)  # inherited by every accepted socket
        self._listener.bind(("127.0.0.1", port))
        self._listener.listen(16)
        self._listener.settimeout(_POLL_S)
        self.port = self._listener.getsockname()[1]
        self.endpoint = f"{proto}/{host}:{self.port}"
        self._threads = [threading.Thread(target=self._accept, name="pdq-link-accept", daemon=True)]
        if self.shape.cut_every_s is not None:
            cutter = threading.Thread(target=self._cut_periodically, name="pdq-link-cut", daemon=True)
            self._threads.append(cutter)
        for t in self._threads:
            t.start()

    # -- faults ------------------------------------------------------------------------------
    def cut(self) -> int:
        """Closes both sides of every current connection now; returns how many it closed."""
        with self._lock:
            current, self._connections = self._connections, []
            self.cuts += 1
        for conn in current:
            conn.close()
        return len(current)

    def stall(self, direction: Direction) -> None:
        """Stops reading ``direction`` on every connection, current and future (a stuck peer)."""
        self._reading[direction].clear()

    def resume(self, direction: Direction) -> None:
        """Reads ``direction`` again."""
        self._reading[direction].set()

    def connections(self) -> int:
        """Connections open now."""
        with self._lock:
            self._connections = [c for c in self._connections if not c.closed]
            return len(self._connections)

    # -- figures -----------------------------------------------------------------------------
    def stats(self) -> dict:
        """The shape asked for and what the link did: per direction chunks, bytes and the
        measured one-way delay (mean, std, p50, p99, p99.9, max, ms); connections accepted,
        refused by the target, cuts."""
        s = self.shape
        return {
            "delay_ms": s.delay_ms,
            "jitter_ms": s.jitter_ms,
            "accepted": self.accepted,
            "refused": self.refused,
            "cuts": self.cuts,
            **{d.value: self._stats[d].as_dict() for d in Direction},
        }

    # -- life cycle --------------------------------------------------------------------------
    def _accept(self) -> None:
        while not self._closed.is_set():
            try:
                client, _ = self._listener.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            self._forward(client)

    def _socket_options(self, sock: socket.socket) -> None:
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)  # as Zenoh's own links
        if self.shape.receive_buffer_bytes is not None:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, self.shape.receive_buffer_bytes)
        if self.shape.segment_bytes is not None:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_MAXSEG, self.shape.segment_bytes)

    def _forward(self, client: socket.socket) -> None:
        client.settimeout(None)
        client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        target = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._socket_options(target)  # before connect: the receive window is agreed then
        target.settimeout(CONNECT_TIMEOUT_S)
        try:
            target.connect(("127.0.0.1", self._target_port))
        except OSError:
            self.refused += 1
            target.close()
            client.close()  # the connecting side sees what it would see without the link
            return
        target.settimeout(None)
        with self._lock:
            self.accepted += 1
            conn = _Connection(self, self.accepted, client, target)
            self._connections = [c for c in self._connections if not c.closed] + [conn]

    def _cut_periodically(self) -> None:
        every = self.shape.cut_every_s or 0.0
        while not self._closed.wait(every):
            self.cut()

    def close(self) -> None:
        """Stops accepting and closes every connection (idempotent)."""
        if self._closed.is_set():
            return
        self._closed.set()
        self._listener.close()
        with self._lock:
            current, self._connections = self._connections, []
        for conn in current:
            conn.close()
        for conn in current:
            conn.join(1.0)
        for t in self._threads:
            t.join(1.0)

    def __enter__(self) -> DelayLink:
        return self

    def __exit__(self, *_exc) -> None:
        self.close()
