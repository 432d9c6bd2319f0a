"""A 1 kHz client in a process of its own, for the benchmarks that kill, restart or soak the
parts of a deployment (`pdq-bench reconnect`, `pdq-bench soak`)::

    python -m pdqik.bench.stream_client --connect ENDPOINT --out FILE.json [--mode client]
        [--zenoh-config FILE] [--seconds S]

It opens its session, prints READY_LINE with the time (time.monotonic_ns(), the same clock in
every process of the machine), waits for the server, approaches the paper's circle, prints
STREAMING_LINE and streams along it at --rate until SIGTERM (or --seconds), keeping on through
any outage. The
answers' arrivals are not kept one by one: only the first one and every gap longer than
GAP_NS between two arrivals (capped at MAX_GAPS), so that a long soak grows nothing. At the
end it waits DRAIN_S for answers in flight and writes FILE: its accounting, deadline misses,
round trips, the gaps and the send times of the targets left without a fate.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time
from array import array
from pathlib import Path

from pdqik.client.connection import ClientOptions, RobotClient
from pdqik.client.ledger import DEFAULT_WINDOW
from pdqik.client.solution import Solution
from pdqik.common.clock import PeriodicSchedule
from pdqik.common.target_paths import circle
from pdqik.proto.pose import Pose
from pdqik.proto.transport import TransportOptions

READY_LINE = "stream-client: ready at"
STREAMING_LINE = "stream-client: streaming at"
#: Two arrivals further apart than this are a gap (a 1 kHz stream answers every ms), ns.
GAP_NS = 20_000_000
MAX_GAPS = 1000
#: After the stream stops, how long answers in flight are waited for, s.
DRAIN_S = 0.5
#: How long the approach to the circle may take, s (under a second on a quiet machine; the motion
#: limits move the robot less per answer when a loaded machine answers less often).
APPROACH_TIMEOUT_S = 60.0
#: The client paces by sleeping only (a spinning client takes the CPU the server needs).
SPIN_NS = 0


class ArrivalLog:
    """The first arrival and the gaps between arrivals (Zenoh's thread writes, one lock).

    Args:
        window: Send times kept, one per sequence, in a ring of this size (the ledger's).
    """

    def __init__(self, window: int = DEFAULT_WINDOW) -> None:
        self._lock = threading.Lock()
        self.first_ns = 0
        self.last_ns = 0
        self.gaps: list[tuple[int, int]] = []
        self.window = window
        self.send_ns = array("q", bytes(8 * window))  # preallocated: nothing grows in a soak

    def sent(self, sequence: int, send_ns: int) -> None:
        """Records the send time of ``sequence``."""
        self.send_ns[sequence % self.window] = send_ns

    def arrived(self, solution: Solution) -> None:
        """on_solution callback: the first arrival and the gaps."""
        now = time.monotonic_ns()
        with self._lock:
            if not self.first_ns:
                self.first_ns = now
            elif now - self.last_ns > GAP_NS and len(self.gaps) < MAX_GAPS:
                self.gaps.append((self.last_ns, now))
            self.last_ns = now


def build_parser() -> argparse.ArgumentParser:
    """The stream client's flags."""
    p = argparse.ArgumentParser(prog="python -m pdqik.bench.stream_client", description=__doc__)
    p.add_argument("--connect", required=True, help="the router's or server's endpoint")
    p.add_argument("--mode", choices=("peer", "client"), default="client", help="Zenoh mode (default client)")
    p.add_argument("--zenoh-config", type=Path, default=None, help="Zenoh JSON5 configuration file")
    p.add_argument("--robot-id", default="paper3", help="the robot to steer (default paper3)")
    p.add_argument("--rate", type=float, default=1000.0, help="targets per second, Hz (default 1000)")
    p.add_argument("--seconds", type=float, default=3600.0, help="longest run, s (default 3600)")
    p.add_argument("--out", type=Path, required=True, help="where the figures go (JSON)")
    return p


def stream(
    client: RobotClient, log: ArrivalLog, rate_hz: float, seconds: float, stop: threading.Event
) -> None:
    """Approaches the start of the robot's circle (sized by its length, from the server), then
    streams along it until ``stop`` or ``seconds``."""
    client.wait_for_server(60.0)
    length_mm = client.info(timeout_s=5.0).total_length_mm
    poses = [Pose.from_sequence(p) for p in circle(length_mm, step_mm=0.01).poses().tolist()]
    client.approach(poses[0], timeout_s=APPROACH_TIMEOUT_S)
    print(f"{STREAMING_LINE} {time.monotonic_ns()}", flush=True)
    sched = PeriodicSchedule(rate_hz)
    end = sched.next_deadline_ns + int(seconds * 1e9)
    k = 0
    while not stop.is_set() and sched.next_deadline_ns < end:
        sched.wait(SPIN_NS, yield_gil=True)
        send_ns = time.monotonic_ns()
        log.sent(client.send_target(poses[k % len(poses)]), send_ns)
        k += 1


def figures(client: RobotClient, log: ArrivalLog, ready_ns: int) -> dict:
    """What the run showed (written to --out)."""
    lost = client.ledger.unresolved()
    return {
        "client_id": client.client_id,
        "ready_ns": ready_ns,
        "first_answer_ns": log.first_ns,
        "last_answer_ns": log.last_ns,
        "gaps_ns": log.gaps,
        "accounting": client.accounting(),
        "missed": client.deadline_missed,
        "expired": client.inbox.counts["expired"],
        "lost_send_ns": [log.send_ns[q % log.window] for q in lost],
        "round_trip_us": client.round_trips.percentiles_us(),
    }


def main(argv: list[str] | None = None) -> int:
    """Runs the stream client; returns 0."""
    args = build_parser().parse_args(argv)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    transport = TransportOptions(
        role="client", mode=args.mode, config_file=args.zenoh_config, connect=(args.connect,)
    )
    log = ArrivalLog()
    options = ClientOptions(robot_id=args.robot_id, transport=transport, open_timeout_s=60.0)
    with RobotClient(options, on_solution=log.arrived) as client:
        ready_ns = time.monotonic_ns()
        print(f"{READY_LINE} {ready_ns}", flush=True)
        stream(client, log, args.rate, args.seconds, stop)
        time.sleep(DRAIN_S)
        args.out.write_text(json.dumps(figures(client, log, ready_ns)), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
