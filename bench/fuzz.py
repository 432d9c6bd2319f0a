"""`pdq-bench fuzz`: a seeded byte-level fuzz of Target payloads and of key expressions under the
robot's prefix, against a real server, with the counters reconciled afterwards.

    pdq-bench fuzz [--payloads N] [--keys N] [--seed S] [--json PATH]

Payloads: valid Targets of the fuzzer's own client, mutated (bytes flipped, cut, inserted,
fields repeated, random bytes, over the size caps), put on ``<p>/<r>/target``. Keys: random key
expressions under ``<p>/<r>/`` (other leaves, deeper chunks, wildcards), each with a random
payload, as puts and as queries. Afterwards the server is stopped and its whole-run counters
must reconcile: every put whose key expression intersects the target key was received
(payloads over Zenoh's 64 KiB cap excepted: Zenoh drops them), received = answered +
superseded + rejected, every answer and every rejection reached the fuzzer, and the server
had no internal error. A fuzz that does not reconcile exits 1.
"""

from __future__ import annotations

import argparse
import json
import random
import time
from collections.abc import Iterator
from pathlib import Path

import zenoh

from pdqik.bench.served import ServedRobot
from pdqik.proto import encoding
from pdqik.proto.codec import encode_target
from pdqik.proto.pose import Pose
from pdqik.proto.transport import SERVER_MAX_MESSAGE_BYTES

DEFAULT_ROBOT = Path(__file__).resolve().parents[1] / "robots" / "paper3.toml"
CLIENT_ID = "fuzzer"
MUTANT_ID = "mutant"
_KEY_CHARS = "abcdefghijklmnopqrstuvwxyz0123456789_-"
_LEAVES = ("target", "solution", "error", "status", "info", "solve", "alive")
#: Puts per burst before a short pause (the server's queue is deep; this keeps it short).
BURST = 200


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of `pdq-bench fuzz`."""
    p.add_argument("--robot", type=Path, default=DEFAULT_ROBOT, help="robot file (default paper3)")
    p.add_argument("--payloads", type=int, default=20_000, help="mutated Target payloads (default 20000)")
    p.add_argument("--keys", type=int, default=2_000, help="random key expressions (default 2000)")
    p.add_argument("--seed", type=int, default=13, help="random seed (default 13)")
    p.add_argument("--json", type=Path, default=None, metavar="PATH", help="write the figures here")


def mutate(rng: random.Random, data: bytes) -> bytes:
    """One byte-level mutation of a payload (seeded)."""
    b = bytearray(data)
    kind = rng.randrange(7)
    if kind == 0 and b:
        b[rng.randrange(len(b))] = rng.randrange(256)
    elif kind == 1 and b:
        del b[rng.randrange(len(b)) :]
    elif kind == 2:
        b.insert(rng.randrange(len(b) + 1), rng.randrange(256))
    elif kind == 3:
        b += b[: rng.randrange(len(b) + 1)] * rng.randint(1, 4)  # fields repeated
    elif kind == 4:
        b = bytearray(rng.randbytes(rng.randrange(64)))
    elif kind == 5:
        b += b"\x29" + rng.randbytes(8) * (rng.choice((10, 200, 8000)))  # over the 1 KiB cap
    else:
        b = bytearray()
    return bytes(b)


def fuzz_payloads(rng: random.Random, robot_id: str, count: int) -> Iterator[bytes]:
    """``count`` payloads, each made (and stamped) when it is taken: a third valid Targets of
    CLIENT_ID, the rest mutated Targets of MUTANT_ID (a mutated sequence cannot put
    CLIENT_ID's valid ones out of order)."""
    for i in range(count):
        pose = Pose((rng.uniform(-40, 40), rng.uniform(-40, 40), rng.uniform(100, 170)))
        if rng.random() < 0.33:
            yield encode_target(robot_id, i + 1, pose, time.monotonic_ns(), CLIENT_ID)
        else:
            yield mutate(rng, encode_target(robot_id, i + 1, pose, time.monotonic_ns(), MUTANT_ID))


def fuzz_keys(rng: random.Random, base: str, count: int) -> list[str]:
    """``count`` key expressions under ``base`` (e.g. "pdq/paper3"), valid for Zenoh."""
    keys = []
    for _ in range(count):
        chunks = [rng.choice((*_LEAVES, "*", "**", "".join(rng.choices(_KEY_CHARS, k=rng.randint(1, 12)))))]
        chunks += ["".join(rng.choices(_KEY_CHARS, k=rng.randint(1, 6))) for _ in range(rng.randrange(3))]
        key = f"{base}/{'/'.join(chunks)}"
        try:
            keys.append(str(zenoh.KeyExpr.autocanonize(key)))
        except zenoh.ZError:
            continue
    return keys


def run_fuzz(args: argparse.Namespace) -> dict:
    """Runs the fuzz against a fresh server; returns the counts and whether they reconcile."""
    from pdqik.server.core.robot import load_robot

    rng = random.Random(args.seed)
    robot_id = load_robot(args.robot).robot_id
    with ServedRobot(args.robot, robot_id) as served:
        session = served.session()
        try:
            served.wait_alive(session)
            subs = _reply_subscribers(session, served.keys)
            time.sleep(0.5)  # the server's publishers learn of the subscribers
            sent = _send(session, served.keys, rng, args)
            time.sleep(1.0)
            seen = _drain_replies(subs)
        finally:
            session.close()
        stats = served.stop()
    counters = stats.get("robots", {}).get(robot_id, {}).get("counters", {})
    internal = stats.get("robots", {}).get(robot_id, {}).get("internal_errors")
    return {
        "seed": args.seed,
        "sent": sent,
        "seen": seen,
        "server": counters,
        **_reconcile(sent, seen, counters, internal),
    }


def _reply_subscribers(session: zenoh.Session, keys) -> dict:
    """Subscribers on the robot's solution and error keys, deep enough for the whole fuzz."""
    fifo = zenoh.handlers.FifoChannel
    return {
        "solutions": session.declare_subscriber(keys.solution, fifo(1 << 20)),
        "errors": session.declare_subscriber(keys.error, fifo(1 << 20)),
    }


def _send(session: zenoh.Session, keys, rng: random.Random, args: argparse.Namespace) -> dict:
    target_key = zenoh.KeyExpr(keys.target)
    pub = session.declare_publisher(keys.target, congestion_control=zenoh.CongestionControl.BLOCK)
    counts = {"target_puts": 0, "dropped_by_zenoh": 0, "key_puts": 0, "key_puts_on_target": 0, "queries": 0}
    for i, payload in enumerate(fuzz_payloads(rng, keys.robot_id, args.payloads)):
        pub.put(payload)
        big = len(payload) > SERVER_MAX_MESSAGE_BYTES - 1024
        counts["dropped_by_zenoh" if big else "target_puts"] += 1
        if i % BURST == BURST - 1:
            time.sleep(0.02)
    base = f"{keys.prefix}/{keys.robot_id}"
    for key in fuzz_keys(rng, base, args.keys):
        payload = rng.randbytes(rng.randrange(256))
        if rng.random() < 0.5:
            session.put(key, payload, congestion_control=zenoh.CongestionControl.BLOCK)
            counts["key_puts"] += 1
            counts["key_puts_on_target"] += zenoh.KeyExpr(key).intersects(target_key)
        else:
            for _ in session.get(key, payload=payload, timeout=0.5):
                pass
            counts["queries"] += 1
    return counts


def _drain_replies(subs: dict) -> dict:
    """The server's answers and rejections the fuzzer saw (by their encoding: the fuzzed puts on
    the same keys carry none), and the fuzzed puts seen there."""
    expected = {"solutions": encoding.SOLUTION, "errors": encoding.ERROR_REPLY}
    seen = {"fuzzed_puts_seen": 0}
    for name, sub in subs.items():
        n = 0
        sample = sub.try_recv()
        while sample is not None:
            if encoding.matches(sample.encoding, expected[name]):
                n += 1
            else:
                seen["fuzzed_puts_seen"] += 1
            sample = sub.try_recv()
        seen[name] = n
    return seen


def _reconcile(sent: dict, seen: dict, c: dict, internal_errors) -> dict:
    expected = sent["target_puts"] + sent["key_puts_on_target"]
    checks = {
        "received_all_puts_on_the_target_key": c.get("received") == expected,
        "received_equals_answered_superseded_rejected": c.get("received")
        == c.get("answered", 0) + c.get("superseded", 0) + c.get("rejected", 0),
        "every_answer_arrived": seen.get("solutions") == c.get("answered"),
        "every_rejection_arrived": seen.get("errors", 0) >= c.get("rejected", 0),
        "no_internal_error": internal_errors == 0,
    }
    return {"expected_received": expected, "checks": checks, "reconciled": all(checks.values())}


def run(args: argparse.Namespace) -> int:
    """Entry point of the sub-command."""
    fig = run_fuzz(args)
    c = fig["server"]
    print(
        f"pdq-bench fuzz (seed {fig['seed']}): sent {fig['sent']}; server received {c.get('received')} "
        f"(expected {fig['expected_received']}), answered {c.get('answered')}, superseded "
        f"{c.get('superseded')}, rejected {c.get('rejected')} (too large {c.get('too_large')}, out of "
        f"order {c.get('out_of_order')}); the fuzzer saw {fig['seen']}"
    )
    print("  " + ", ".join(f"{k}: {'yes' if v else 'NO'}" for k, v in fig["checks"].items()))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(fig, indent=2) + "\n", encoding="utf-8")
    return 0 if fig["reconciled"] else 1
