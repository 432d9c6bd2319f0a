"""The clients of one robot: who is steering, each one's pending target, sequence order and age floor.

Protocol 2 gives every Target a client_id. Per client the server keeps:

* the last sequence taken (a Target not above it is out of order: it is not solved);
* at most one pending target (an older one still pending is superseded by a newer one of the
  same client only, and listed in that client's next Solution);
* the floor F of (server receipt - client send), which turns the client's send stamp into an
  age on the server's clock: ``origin = client_send + F`` is when the target would have been
  taken in with the least delay seen from that client, and ``now - origin`` its age. F is the
  smallest delay seen, allowed to rise by FLOOR_RISE_PER_S of the client's clock (so that the
  two hosts' clocks may drift apart by up to 100 ppm); after a stall of S seconds an age is
  underestimated by at most S * FLOOR_RISE_PER_S (200 us after 2 s).

At most ``max_clients`` clients are known at once; a client that sent nothing for ``idle_ns``
is forgotten at the next ``evict_idle`` (its slot freed). Not thread-safe: the loop's thread only.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pdqik.proto.errors import BusyError, OutOfOrderError

if TYPE_CHECKING:
    from pdqik.proto.codec import DecodedTarget

#: How fast a client's delay floor may rise, per unit of its clock: 100 ppm.
FLOOR_RISE_PER_S = 1e-4
_FLOOR_RISE_DIVISOR = round(1 / FLOOR_RISE_PER_S)
#: Clients one robot serves at once, by default.
DEFAULT_MAX_CLIENTS = 8
#: A client that sent nothing this long is forgotten, by default, s.
DEFAULT_CLIENT_IDLE_S = 10.0


class ClientState:
    """One client of a robot, and its pending target.

    Attributes:
        client_id: The client's id.
        id_bytes: The same as ASCII bytes (what the Solution echoes).
        last_sequence: The last sequence taken from it (0: none yet).
        last_seen_ns: When its last target was taken in, server clock, ns.
        pending: Its target waiting to be answered (a DecodedTarget), or None.
        receive_ns: When the pending target was taken in, server clock, ns.
        origin_ns: client send + floor of the pending target, server clock, ns: its age starts here.
        skipped: Sequences of its targets superseded since its last answer.
    """

    __slots__ = (
        "_floor_client_ns",
        "_floor_ns",
        "client_id",
        "id_bytes",
        "last_seen_ns",
        "last_sequence",
        "origin_ns",
        "pending",
        "receive_ns",
        "skipped",
    )

    def __init__(self, client_id: str, now_ns: int = 0) -> None:
        self.client_id = client_id
        self.id_bytes = client_id.encode("ascii")
        self.last_sequence = 0
        self.last_seen_ns = now_ns
        self.pending: DecodedTarget | None = None
        self.receive_ns = self.origin_ns = 0
        self.skipped: list[int] = []
        self._floor_ns: int | None = None
        self._floor_client_ns = 0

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
        floor = self._floor_ns
        if floor is None:
            floor = delay
        else:
            elapsed = client_send_ns - self._floor_client_ns
            if elapsed > 0:
                floor += elapsed // _FLOOR_RISE_DIVISOR  # integer math: the hot path
            if delay < floor:  # noqa: PLR1730 - hot path: a compare, not a call
                floor = delay
        self._floor_ns, self._floor_client_ns = floor, client_send_ns
        return client_send_ns + floor


class ClientTable:
    """The clients of one robot (see the module docstring).

    Args:
        max_clients: Clients known at once, >= 1.
        idle_ns: A client silent this long is forgotten, ns.
    """

    def __init__(self, max_clients: int = DEFAULT_MAX_CLIENTS, idle_ns: int = 10_000_000_000) -> None:
        self.max_clients = max_clients
        self.idle_ns = idle_ns
        self._clients: dict[str, ClientState] = {}
        self.pending: list[ClientState] = []  # clients with a pending target, in arrival order

    def __len__(self) -> int:
        return len(self._clients)

    def get(self, client_id: str, now_ns: int) -> ClientState | None:
        """The client's state, created if there is room; None when the table is full."""
        client = self._clients.get(client_id)
        if client is None:
            if len(self._clients) >= self.max_clients:
                self.evict_idle(now_ns)
                if len(self._clients) >= self.max_clients:
                    return None
            client = self._clients[client_id] = ClientState(client_id, now_ns)
        return client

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


def busy_error(robot_id: str, table: ClientTable, target: DecodedTarget) -> BusyError:
    """The error answering a target from one client more than the table's cap."""
    return BusyError(
        f"robot {robot_id!r} already has {table.max_clients} clients (the cap, --max-clients); "
        f"target sequence {target.sequence} of client {target.client_id!r} is not solved; "
        f"retry once a client has been silent for {table.idle_ns / 1e9:g} s",
        sequence=target.sequence,
        client_id=target.client_id,
    )


def out_of_order_error(target: DecodedTarget, last: int) -> OutOfOrderError:
    """The error answering a target whose sequence is not above ``last``, its client's last."""
    return OutOfOrderError(
        f"target sequence {target.sequence} of client {target.client_id!r} is not above its last "
        f"one ({last}): not solved (a newer target was already taken); sequences must increase "
        f"per client, and a client that restarts its count uses a new client_id",
        sequence=target.sequence,
        client_id=target.client_id,
    )
