"""A stuck peer: a session that keeps sending info queries while it no longer reads its socket.

    python -m pdqik.bench.stuck_peer --connect tcp/127.0.0.1:7448 --robot-id paper3 --out peer.json

The process itself is an ordinary querier: it opens a session (peer or client mode), waits for
one info reply (so that the route to the robot's queryable exists), says READY_LINE, then sends
``--rate`` info queries per second (Zenoh's default query settings, as any client would) until
SIGTERM or ``--seconds``. What makes it stuck is the link it talks through: `StuckPeer` starts it
behind a DelayLink whose direction towards it stops reading once it is ready, so that every
reply piles up towards it. At the end it writes its counts (queries sent, replies and error
replies received, queries its own session timed out, queries ended) to ``--out``, before it
closes its session.

Used by `pdq-bench attack --kind stuck-peer` and the tests of a stuck peer's isolation.
"""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from pdqik.bench.errors import BenchError
from pdqik.common.delay_link import DelayLink
from pdqik.common.link_shape import Direction, LinkShape
from pdqik.common.processes import stop_child, wait_while_running

READY_LINE = "stuck-peer: ready"
#: The error reply a Zenoh 1.10 session gives its own query whose timeout passed unanswered.
TIMEOUT_ERROR = b"Timeout"
#: Info queries per second by default (issue 20: a stuck peer at ~500/s froze the loop).
DEFAULT_RATE_HZ = 500.0
#: SO_RCVBUF of the link's sockets, bytes: small, so that the replies back up within a second.
STUCK_RECEIVE_BUFFER_BYTES = 4096
#: The peer's Zenoh batch size, bytes. A link's batches are the smaller of its two ends' sizes,
#: so the server's transmit queue towards this peer (16 batches) holds 16 x this many bytes of
#: replies: with Zenoh's 64 KiB it would take ~7 s of replies to fill, with 2 KiB well under 1 s.
STUCK_BATCH_BYTES = 2048
#: TCP segment size of the stuck link, bytes: Ethernet's (the kernel sizes the server's send
#: buffer from it, as on a real network; see delay_link.LinkShape.segment_bytes).
ETHERNET_SEGMENT_BYTES = 1448
START_TIMEOUT_S = 60.0
#: How often the peer writes its counts so far, s.
WRITE_EVERY_S = 0.25
#: How long the peer may take to end after SIGTERM before it is killed, s (its counts are on disk).
STOP_TIMEOUT_S = 10.0


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="stuck-peer", description=__doc__)
    p.add_argument("--connect", required=True, help="endpoint (the stuck link's)")
    p.add_argument("--mode", choices=("peer", "client"), default="peer", help="Zenoh mode (default peer)")
    p.add_argument("--robot-id", default="paper3", help="robot whose info it queries")
    p.add_argument("--rate", type=float, default=DEFAULT_RATE_HZ, help="info queries per second")
    p.add_argument("--seconds", type=float, default=60.0, help="stop after this long at most, s")
    p.add_argument("--out", type=Path, required=True, help="where its counts go (JSON)")
    p.add_argument(
        "--batch-size", type=int, default=STUCK_BATCH_BYTES, help="its Zenoh batch size, bytes (see above)"
    )
    return p


class _Counts:
    """What came back (Zenoh calls back from its own threads)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.replies = self.errors = self.timeouts = self.ended = 0

    def reply(self, reply) -> None:
        with self.lock:
            if reply.ok is not None:
                self.replies += 1
            elif reply.err.payload.to_bytes() == TIMEOUT_ERROR:
                self.timeouts += 1  # made by its own session when a query's timeout passed
            else:
                self.errors += 1

    def end(self) -> None:
        with self.lock:
            self.ended += 1


def main(argv: list[str] | None = None) -> int:
    """Runs the stuck peer (see the module docstring)."""
    import zenoh

    from pdqik.proto.keys import RobotKeys
    from pdqik.proto.transport import TransportOptions, open_session, zenoh_config

    args = _parser().parse_args(argv)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    keys = RobotKeys.for_robot(args.robot_id)
    config = zenoh_config(TransportOptions(role="client", mode=args.mode, connect=(args.connect,)))
    config.insert_json5("transport/link/tx/batch_size", json.dumps(args.batch_size))
    session = open_session(config, describe=(args.connect,))
    counts = _Counts()
    deadline = time.monotonic() + START_TIMEOUT_S
    while counts.replies + counts.errors == 0 and time.monotonic() < deadline and not stop.is_set():
        for reply in session.get(keys.info, timeout=1.0):
            counts.reply(reply)
    print(f"{READY_LINE} {time.monotonic_ns()}", flush=True)
    sent, period = 0, 1.0 / args.rate
    start = next_t = written = time.monotonic()
    while not stop.is_set() and next_t - start < args.seconds:
        session.get(keys.info, zenoh.handlers.Callback(counts.reply, counts.end))
        sent += 1
        next_t += period
        if next_t - written >= WRITE_EVERY_S:  # a peer killed before its end leaves its counts
            written = next_t
            _write(args.out, counts, sent, next_t - start)
        stop.wait(max(0.0, next_t - time.monotonic()))
    _write(args.out, counts, sent, time.monotonic() - start)
    session.close()
    return 0


def _write(out: Path, counts: _Counts, sent: int, elapsed_s: float) -> None:
    """Writes the counts so far to ``out`` (replaced at once: a reader never sees half a file)."""
    with counts.lock:
        figures: dict[str, float] = {
            "sent": sent,
            "replies": counts.replies,
            "errors": counts.errors,
            "timeouts": counts.timeouts,
            "ended": counts.ended,
            "rate_hz": sent / elapsed_s if elapsed_s > 0 else 0.0,
        }
    part = out.with_name(out.name + ".part")
    part.write_text(json.dumps(figures) + "\n", encoding="utf-8")
    part.replace(out)


class StuckPeer:
    """The stuck peer process behind a link to ``target`` that stops reading towards it once the
    peer is ready (context manager: always stopped).

    Args:
        target: The server's (peer mode) or the router's endpoint.
        folder: Where its log and counts go.
        mode: "peer" or "client" (through a router).
        robot_id: The robot it queries.
        rate_hz: Info queries per second.
    """

    def __init__(
        self, target: str, folder: Path, mode: str, robot_id: str, rate_hz: float = DEFAULT_RATE_HZ
    ) -> None:
        shape = LinkShape(
            receive_buffer_bytes=STUCK_RECEIVE_BUFFER_BYTES, segment_bytes=ETHERNET_SEGMENT_BYTES
        )
        self.link = DelayLink(target, shape)
        self.log_path, self.out_path = folder / "stuck-peer.log", folder / "stuck-peer.json"
        cmd = [sys.executable, "-m", "pdqik.bench.stuck_peer", "--connect", self.link.endpoint]
        cmd += ["--mode", mode, "--robot-id", robot_id, "--rate", f"{rate_hz:g}", "--out", str(self.out_path)]
        with open(self.log_path, "wb") as log:
            self.proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)

    def log(self) -> str:
        """What the process printed."""
        return self.log_path.read_text(errors="replace")

    def wait_ready(self, timeout_s: float = START_TIMEOUT_S) -> None:
        """Waits until the peer got its first reply and sends its queries.

        Raises:
            BenchError: the peer did not get its first reply within ``timeout_s``.
        """
        if not wait_while_running(self.proc, lambda: READY_LINE in self.log(), timeout_s, 0.01):
            raise BenchError(f"the stuck peer did not start: {self.log()[-2000:]}")

    def get_stuck(self, timeout_s: float = START_TIMEOUT_S) -> None:
        """Waits until the peer is ready (``wait_ready``), then stops reading towards it."""
        self.wait_ready(timeout_s)
        self.link.stall(Direction.DOWN)

    def stop(self) -> dict:
        """Stops the peer (SIGTERM, killed after STOP_TIMEOUT_S) and the link; returns the peer's
        counts and the link's figures ({} counts if it wrote none)."""
        stop_child(self.proc, STOP_TIMEOUT_S)
        link = self.link.stats()
        self.link.close()
        counts = json.loads(self.out_path.read_text()) if self.out_path.exists() else {}
        return {"peer": counts, "link": {k: link[k] for k in ("accepted", "cuts", "up", "down")}}

    def __enter__(self) -> StuckPeer:
        return self

    def __exit__(self, *_exc) -> None:
        if self.proc.poll() is None:
            self.stop()
        self.link.close()


if __name__ == "__main__":
    sys.exit(main())
