"""The clients of one robot: the delay floor that ages targets, the cap, yielding and idle eviction."""

from __future__ import annotations

import random

from pdqik.server.runtime.clients import FLOOR_WINDOW_NS, ClientState, ClientTable

US = 1_000
MS = 1_000_000
S = 1_000_000_000
OFFSET = 3 * S + 123  # the server's clock ahead of the client's: any offset works


def _age(c: ClientState, send_ns: int, receive_ns: int) -> int:
    return receive_ns - c.origin_of(send_ns, receive_ns)


def _stream(c: ClientState, start_s: float, seconds: float, step_ns: int = 0, delay_ns: int = 50 * US):
    """Ages of a 1 kHz stream sent at client times from start_s, its stamps shifted by step_ns."""
    ages = []
    for k in range(round(seconds * 1000)):
        send = round(start_s * S) + k * MS
        ages.append(_age(c, send + step_ns, OFFSET + send + delay_ns))
    return ages


def test_the_first_target_defines_the_floor_so_its_age_is_zero():
    c = ClientState("a")
    assert c.origin_of(client_send_ns=5 * S, receive_ns=7 * S + 40_000) == 7 * S + 40_000


def test_a_target_queued_behind_a_stall_is_as_old_as_the_stall():
    c = ClientState("a")
    _stream(c, 1.0, 0.1)  # 50 us one way
    # sent at client time 1.1 s, taken in 200 ms later (the server was stopped)
    assert _age(c, 1_100 * MS, OFFSET + 1_300 * MS + 50 * US) == 200 * MS


def test_a_smaller_delay_lowers_the_floor_at_once():
    c = ClientState("a")
    _stream(c, 1.0, 0.05, delay_ns=100 * US)
    assert _age(c, 1_050 * MS, OFFSET + 1_050 * MS + 60 * US) == 0
    assert _age(c, 1_051 * MS, OFFSET + 1_051 * MS + 100 * US) == 40 * US


def test_a_clock_step_back_costs_at_most_two_windows():
    c = ClientState("a")
    _stream(c, 1.0, 1.0)
    ages = _stream(c, 2.0, 1.0, step_ns=-1 * S)  # the client's clock steps back by 1 s
    assert max(ages) == 1 * S
    settled = 2 * FLOOR_WINDOW_NS // MS
    assert max(ages[settled:]) == 0


def test_one_stamp_from_the_future_costs_at_most_two_windows():
    c = ClientState("a")
    _stream(c, 1.0, 1.0)
    assert _age(c, 2 * S + 1 * S, OFFSET + 2 * S + 50 * US) == 0  # 1 s ahead: the floor drops by 1 s
    ages = _stream(c, 2.001, 1.0)
    assert max(ages[: FLOOR_WINDOW_NS // MS // 2]) >= 1 * S - 1 * MS
    assert max(ages[2 * FLOOR_WINDOW_NS // MS :]) == 0


def test_targets_queued_behind_a_long_server_stall_keep_their_ages():
    c = ClientState("a")
    _stream(c, 1.0, 0.5)
    # the client sent on at 1 kHz while the server was stopped for 2 s; its loop takes them in
    stalled = [_age(c, 1_500 * MS + k * MS, OFFSET + 3_500 * MS + k * 2 * US) for k in range(100)]
    assert stalled[0] == 2 * S - 50 * US and stalled[-1] == 2 * S - 50 * US - 99 * (MS - 2 * US)


def test_random_steps_and_spikes_never_keep_ages_up_beyond_two_windows():
    rng = random.Random(20)
    for _ in range(50):
        c = ClientState("a")
        _stream(c, 1.0, 0.6, delay_ns=rng.randint(10, 5000) * US)
        step = rng.choice((-1, 1)) * rng.randint(1, 10_000) * MS  # a step of up to 10 s either way
        delay = rng.randint(10, 5000) * US
        ages = _stream(c, 1.6, 1.2, step_ns=step, delay_ns=delay)
        assert max(ages[2 * FLOOR_WINDOW_NS // MS + 1 :]) == 0, step


def test_a_client_is_admitted_only_when_it_is_asked_for():
    table = ClientTable(max_clients=2)
    assert table.find("a") is None and len(table) == 0
    a = table.admit("a", 0)
    assert a is not None and table.find("a") is a and len(table) == 1


def test_a_full_table_refuses_a_new_client_while_every_client_steers():
    table = ClientTable(max_clients=2, idle_ns=10 * S, yield_ns=1 * S)
    a, b = table.admit("a", 0), table.admit("b", 0)
    assert a is not None and b is not None
    a.last_seen_ns = b.last_seen_ns = 500 * MS
    assert table.admit("c", 900 * MS) is None
    b.last_seen_ns = 900 * MS
    c = table.admit("c", 1_600 * MS)  # a has been silent for 1.1 s: it yields
    assert c is not None and table.find("a") is None and table.find("b") is b
    assert table.yielded == 1 and len(table) == 2


def test_a_client_with_a_pending_target_never_yields_nor_is_forgotten():
    table = ClientTable(max_clients=1, idle_ns=1, yield_ns=1)
    client = table.admit("a", 0)
    assert client is not None
    client.pending = object()  # type: ignore[assignment]  # any target
    assert table.evict_idle(10 * S) == 0 and table.admit("b", 10 * S) is None
    assert table.active(10 * S) == 0  # silent, but still known


def test_idle_clients_are_forgotten():
    table = ClientTable(max_clients=4, idle_ns=10 * MS)
    table.admit("a", 0)
    table.admit("b", 5 * MS)
    assert table.evict_idle(12 * MS) == 1 and table.find("a") is None and table.find("b") is not None
