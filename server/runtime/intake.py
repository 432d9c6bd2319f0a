"""Taking in one robot's received payloads: decode, admit the client, keep sequences in order,
supersede (clients.py has the rules).

Every payload is counted. The compiled decoder (compiled_wire.py) reads a canonical valid Target
straight into a free slot; anything it does not accept goes to the Python decoder, which either
accepts it or names what is wrong, and a bad one is answered at once with an ErrorReply (and its
client id, when it could be read). A valid target finds its client (a new one is admitted only
now, for an accepted target: one more than the cap while all steer is BUSY; sequence 0 is
INVALID_TARGET; a sequence not above the client's last: SUPERSEDED), gets its origin (client
send + the client's delay floor) and its maximum age, and becomes that client's pending target;
the one that client had pending is superseded (its sequence is kept for that client's
Solution). The slot it was decoded into becomes the client's, and the client's old one is free.

Not thread-safe: the loop's thread only.
"""

from __future__ import annotations

import struct
from collections.abc import Callable

from pdqik.proto.codec import DecodedTarget, decode_target
from pdqik.proto.errors import InternalServerError, ProtocolError, TooLargeError
from pdqik.proto.limits import MAX_TARGET_PAYLOAD_BYTES, check_payload_size
from pdqik.server.runtime.clients import (
    ClientState,
    ClientTable,
    busy_error,
    out_of_order_error,
    sequence_zero_error,
)
from pdqik.server.runtime.compiled_wire import (
    SLOT_INTAKE,
    SLOT_INTAKE_OFFSET,
    TargetSlot,
    WireCodec,
    new_slot,
)
from pdqik.server.runtime.telemetry import Counters

#: sequence, client send time, client id offset and length, max age of a decoded slot.
_HEAD = struct.Struct("<Qq56xqqd")

Reject = Callable[[ProtocolError], object]


class TargetIntake:
    """Takes in the payloads of one robot's clients.

    Args:
        robot_id: The robot.
        codec: Its wire codec.
        clients: Its client table (the pending clients are its ``pending`` list).
        counters: The robot's counters (``received`` counted here).
        reject: Counts a rejected target and publishes its ErrorReply.
        max_age_ns: A target's maximum age when it sets none, ns.
    """

    def __init__(
        self,
        robot_id: str,
        codec: WireCodec,
        clients: ClientTable,
        counters: Counters,
        reject: Reject,
        max_age_ns: int,
    ) -> None:
        self.robot_id = robot_id
        self.clients = clients
        self._find = clients.by_id.get
        self._pending = clients.pending
        self._codec, self._counters, self._reject = codec, counters, reject
        self._decode, self._robot = codec.decoder, codec.robot
        self._max_age_ns = max_age_ns
        self._scratch = new_slot()
        self._head = _HEAD.unpack_from
        self._intake = SLOT_INTAKE.pack_into

    def take(self, data: bytes, receive_ns: int) -> None:
        """Takes one received payload: a bad one is rejected at once, a valid one becomes its
        client's pending target (superseding the one that client had pending).

        Args:
            data: The payload.
            receive_ns: When it was taken from the transport, time.monotonic_ns().
        """
        self._counters.received += 1
        scratch = self._scratch
        n = len(data)
        if n <= MAX_TARGET_PAYLOAD_BYTES and not self._decode(self._robot, data, n, scratch):
            seq, stamp, id_at, id_len, max_age = self._head(scratch)
            key = data[id_at : id_at + id_len]
        else:  # not a canonical valid Target: the Python decoder decides
            decoded = self._decode_in_python(data)
            if decoded is None:
                return
            seq, stamp, max_age, key = decoded
        client = self._find(key)
        if client is None or seq <= client.last_sequence:  # new, out of order, or sequence 0
            client = self._check(client, seq, key.decode("ascii"), receive_ns)
            if client is None:
                return
        # the target (in the scratch slot) becomes the client's pending one
        client.last_sequence = seq
        client.last_seen_ns = client.receive_ns = receive_ns
        origin = client.origin_of(stamp, receive_ns)
        self._intake(
            scratch,
            SLOT_INTAKE_OFFSET,
            receive_ns,
            origin,
            round(max_age * 1e6) if max_age else self._max_age_ns,
        )
        if client.pending is None:
            self._pending.append(client)
        else:
            client.skipped.append(client.pending)
        client.pending = seq
        self._scratch, client.slot = client.slot, scratch  # the client's old slot is free again

    def take_too_large(self, size: int) -> None:
        """Counts and rejects a payload of ``size`` bytes over the cap, without reading it."""
        self._counters.received += 1
        try:
            check_payload_size(size)
        except TooLargeError as err:
            self._reject(err)
            return
        raise InternalServerError(f"take_too_large({size}) for a payload within the cap; call take()")

    def _check(
        self, client: ClientState | None, seq: int, client_id: str, receive_ns: int
    ) -> ClientState | None:
        """The client of a target that is not plainly the next of a known client: sequence 0 and
        out-of-order targets are rejected, a new client is admitted or answered BUSY (None)."""
        if seq == 0:
            self._reject(sequence_zero_error(client_id))
            return None
        if client is None:
            client = self.clients.admit(client_id, receive_ns)
            if client is None:
                self._reject(busy_error(self.robot_id, self.clients, seq, client_id))
            return client
        self._reject(out_of_order_error(seq, client_id, client.last_sequence))
        return None

    def _decode_in_python(self, data: bytes) -> tuple[int, int, float, bytes] | None:
        """A payload the compiled decoder did not accept, decoded by the Python decoder into the
        scratch slot: (sequence, client send time, max age, client id as bytes), or None when it
        was rejected (an ErrorReply went out)."""
        try:
            target = decode_target(data, expected_robot_id=self.robot_id)
        except ProtocolError as err:
            self._reject(err)
            return None
        fill_slot(self._scratch[0], target)
        return (
            target.sequence,
            target.client_send_time_ns,
            target.max_age_ms,
            target.client_id.encode("ascii"),
        )


def fill_slot(slot: TargetSlot, target: DecodedTarget) -> None:
    """Writes a target the Python decoder accepted into ``slot``, as the compiled decoder would."""
    ident = target.client_id.encode("ascii")
    slot.sequence, slot.client_send_time_ns = target.sequence, target.client_send_time_ns
    slot.pose[:] = target.pose.as_tuple()
    slot.client_id_offset, slot.client_id_len = 0, len(ident)
    slot.max_age_ms = target.max_age_ms
    slot.client_id = ident
