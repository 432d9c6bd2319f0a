"""The clients of one robot: who is steering, each one's pending target, sequence order and age floor.

Protocol 2 gives every Target a client_id. Per client the server keeps:

* the last sequence taken (a Target not above it is out of order: it is not solved);
* at most one pending target (an older one still pending is superseded by a newer one of the
  same client only, and listed in that client's next Solution);
* the floor F of (server receipt - client send), which turns the client's send stamp into an
  age on the server's clock: ``origin = client_send + F`` is when the target would have been
  taken in with the least delay seen lately from that client, and ``now - origin`` its age. F is
  the least delay of the current window of FLOOR_WINDOW_NS of server time and of the last window
  before it (however long ago: targets queued behind a stall of the server keep their ages), so
  any step of the client's clock, a stamp from the future or a wrong first stamp shifts that
  client's ages for at most two windows of its targets (0.5 s of streaming), and drift between
  the hosts' clocks never accumulates. The age so shows the link's jitter and any queueing, not
  a constant latency (the client sees that in its own round trip).

A client holds a slot from its first accepted target (a refused one creates nothing). At most
``max_clients`` are known at once: a client that sent nothing for ``idle_ns`` is forgotten at the
next ``evict_idle``, and while the table is full a new client takes the slot of the one silent
longest, once that one has sent nothing for ``yield_ns``. Not thread-safe: the loop's thread only.
"""

from __future__ import annotations

from pdqik.proto.errors import BusyError, InvalidTargetError, OutOfOrderError
from pdqik.server.runtime.compiled_wire import new_slot

#: The floor of a client's delay is the least of the current and the previous window, ns.
FLOOR_WINDOW_NS = 250_000_000
#: Clients one robot serves at once, by default: one configuration that every client moves, so
#: a few operators and tools; the cap bounds the per-client state and the work of one tick.
DEFAULT_MAX_CLIENTS = 8
#: A client that sent nothing this long is forgotten, by default, s.
DEFAULT_CLIENT_IDLE_S = 10.0
#: While the table is full, a client silent this long yields its slot to a new one, by default, s.
DEFAULT_CLIENT_YIELD_S = 1.0


class ClientState:
    """One client of a robot, and its pending target.

    Attributes:
        client_id: The client's id.
        id_bytes: The same as ASCII bytes (the table's key).
        last_sequence: The last sequence taken from it (0: none yet).
        last_seen_ns: When its last accepted target was taken in, server clock, ns.
        pending: The sequence of its target waiting to be answered, or None.
        slot: That target, decoded, with its receipt, origin (client send + floor: its age
            starts there) and maximum age (compiled_wire.new_slot: what the answer step reads).
        receive_ns: When the pending target was taken in, server clock, ns.
        skipped: Sequences of its targets superseded since its last answer.
    """

    __slots__ = (
        "_floor_bucket",
        "_floor_cur",
        "_floor_prev",
        "client_id",
        "id_bytes",
        "last_seen_ns",
        "last_sequence",
        "pending",
        "receive_ns",
        "skipped",
        "slot",
    )

    def __init__(self, client_id: str, now_ns: int = 0) -> None:
        self.client_id = client_id
        self.id_bytes = client_id.encode("ascii")
        self.last_sequence = 0
        self.last_seen_ns = now_ns
        self.pending: int | None = None
        self.slot = new_slot()
        self.receive_ns = 0
        self.skipped: list[int] = []
        self._floor_bucket: int | None = None
        self._floor_cur = self._floor_prev = 0

    def origin_of(self, client_send_ns: int, receive_ns: int) -> int:
        """Updates the floor with one target and returns its origin (client send + floor), ns.

        Args:
            client_send_ns: The target's client_send_time_ns (client clock); 0 = not set: the
                target is aged from its receipt, as in protocol 1.
            receive_ns: When it was taken in (server clock).
        """
        if client_send_ns == 0:
            return receive_ns
        delay = receive_ns - client_send_ns
        bucket = receive_ns // FLOOR_WINDOW_NS
        last = self._floor_bucket
        if bucket != last:
            # the last window before this one, even after a gap: a target queued behind a stall
            # of the server keeps its age
            self._floor_prev = self._floor_cur if last is not None else delay
            self._floor_cur, self._floor_bucket = delay, bucket
        elif delay < self._floor_cur:
            self._floor_cur = delay
        prev, cur = self._floor_prev, self._floor_cur
        return client_send_ns + (prev if prev < cur else cur)


class ClientTable:
    """The clients of one robot (see the module docstring).

    Args:
        max_clients: Clients known at once, >= 1.
        idle_ns: A client silent this long is forgotten, ns.
        yield_ns: While the table is full, a client silent this long yields its slot, ns.
    """

    def __init__(
        self,
        max_clients: int = DEFAULT_MAX_CLIENTS,
        idle_ns: int = round(DEFAULT_CLIENT_IDLE_S * 1e9),
        yield_ns: int = round(DEFAULT_CLIENT_YIELD_S * 1e9),
    ) -> None:
        self.max_clients = max_clients
        self.idle_ns = idle_ns
        self.yield_ns = min(yield_ns, idle_ns)
        #: The clients by id, as ASCII bytes (the intake looks them up here directly).
        self.by_id: dict[bytes, ClientState] = {}
        self._clients = self.by_id
        self.pending: list[ClientState] = []  # clients with a pending target, in arrival order
        self.yielded = 0  # slots taken over from a silent client while the table was full

    def __len__(self) -> int:
        return len(self._clients)

    def find(self, client_id: bytes | str) -> ClientState | None:
        """The client's state, or None when it holds no slot (its id as ASCII bytes on the hot
        path, or as text)."""
        return self._clients.get(client_id.encode("ascii") if isinstance(client_id, str) else client_id)

    def admit(self, client_id: bytes | str, now_ns: int) -> ClientState | None:
        """A slot for a new client whose first target is being accepted; None when every slot
        belongs to a client that sent within ``yield_ns`` (or has a target pending)."""
        if len(self._clients) >= self.max_clients and not self._make_room(now_ns):
            return None
        text = client_id.decode("ascii") if isinstance(client_id, bytes) else client_id
        client = ClientState(text, now_ns)
        self._clients[client.id_bytes] = client
        return client

    def _make_room(self, now_ns: int) -> bool:
        """Frees a slot: the idle clients go, else the one silent longest if over yield_ns."""
        if self.evict_idle(now_ns):
            return True
        silent = [c for c in self._clients.values() if c.pending is None]
        oldest = min(silent, key=lambda c: c.last_seen_ns, default=None)
        if oldest is None or now_ns - oldest.last_seen_ns < self.yield_ns:
            return False
        del self._clients[oldest.id_bytes]
        self.yielded += 1
        return True

    def evict_idle(self, now_ns: int) -> int:
        """Forgets the clients silent for idle_ns that have nothing pending; returns how many."""
        idle = [
            cid
            for cid, c in self._clients.items()
            if c.pending is None and now_ns - c.last_seen_ns > self.idle_ns
        ]
        for cid in idle:
            del self._clients[cid]
        return len(idle)

    def active(self, now_ns: int) -> int:
        """Clients that sent a target within idle_ns."""
        return sum(1 for c in self._clients.values() if now_ns - c.last_seen_ns <= self.idle_ns)


def busy_error(robot_id: str, table: ClientTable, sequence: int, client_id: str) -> BusyError:
    """The error answering a target from one client more than the table's cap."""
    return BusyError(
        f"robot {robot_id!r} is steered by {len(table)} clients, the cap (pdq-server --max-clients "
        f"{table.max_clients}), and each sent a target within the last {table.yield_ns / 1e9:g} s: "
        f"target sequence {sequence} of client {client_id!r} is not solved; retry "
        f"(a slot frees when a client has been silent for {table.yield_ns / 1e9:g} s)",
        sequence=sequence,
        client_id=client_id,
    )


def out_of_order_error(sequence: int, client_id: str, last: int) -> OutOfOrderError:
    """The error answering a target whose sequence is not above ``last``, its client's last."""
    return OutOfOrderError(
        f"target sequence {sequence} of client {client_id!r} is not above its last "
        f"one ({last}): not solved (a newer target was already taken); sequences must increase "
        f"per client, and a client that restarts its count uses a new client_id",
        sequence=sequence,
        client_id=client_id,
    )


def sequence_zero_error(client_id: str) -> InvalidTargetError:
    """The error answering a target of sequence 0 (sequences start at 1)."""
    return InvalidTargetError(
        f"target of client {client_id!r} has sequence 0: not solved; a client's sequences "
        f"start at 1 and rise with every target (0 is protobuf's unset value)",
        sequence=0,
        client_id=client_id,
    )
