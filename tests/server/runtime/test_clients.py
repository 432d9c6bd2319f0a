"""The clients of one robot: the cap, idle eviction and the delay floor that ages targets."""

from __future__ import annotations

import pytest

from pdqik.server.runtime.clients import FLOOR_RISE_PER_S, ClientState, ClientTable

MS = 1_000_000
S = 1_000_000_000


def test_the_first_target_defines_the_floor_so_its_age_is_zero():
    c = ClientState("a")
    assert c.origin_of(client_send_ns=5 * S, receive_ns=7 * S + 40_000) == 7 * S + 40_000


def test_a_target_queued_behind_a_stall_is_as_old_as_the_stall():
    c = ClientState("a")
    offset = 3 * S  # the server's clock runs 3 s ahead of the client's: any offset works
    c.origin_of(1, offset + 50_000)  # best case: 50 us one way (0 would mean "not set")
    # sent at client time 1 s, taken in 2 s later (the server was stopped)
    origin = c.origin_of(1 * S, offset + 3 * S + 50_000)
    age = (offset + 3 * S + 50_000) - origin
    assert age == pytest.approx(2 * S, abs=FLOOR_RISE_PER_S * S)  # less the allowed drift


def test_the_floor_follows_a_smaller_delay_at_once_and_a_larger_one_slowly():
    c = ClientState("a")
    c.origin_of(0, 100_000)
    assert c.origin_of(1 * S, 1 * S + 60_000) == 1 * S + 60_000  # a better case: the floor drops
    # the clocks drift apart by 1 ms over 10 s: the floor rises by at most 100 ppm of 10 s
    origin = c.origin_of(11 * S, 11 * S + 1_060_000)
    assert origin == 11 * S + 60_000 + int(10 * S * FLOOR_RISE_PER_S)


def test_a_full_table_refuses_a_new_client_until_one_is_idle():
    table = ClientTable(max_clients=2, idle_ns=10 * MS)
    assert table.get("a", 0) is not None and table.get("b", 0) is not None
    assert table.get("c", 5 * MS) is None
    a = table.get("a", 5 * MS)
    assert a is not None  # a known client is always served
    a.last_seen_ns = 15 * MS  # the responder stamps each target it takes
    assert table.get("c", 20 * MS) is not None  # b was silent for 20 ms: forgotten, a was not
    assert len(table) == 2


def test_a_client_with_a_pending_target_is_never_forgotten():
    table = ClientTable(max_clients=1, idle_ns=1)
    client = table.get("a", 0)
    client.pending = object()
    assert table.evict_idle(10 * S) == 0 and table.get("b", 10 * S) is None
    assert table.active(10 * S) == 0  # silent, but still known
