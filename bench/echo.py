"""The transport floor of `pdq-bench loop --compare-echo`: a reply process without solver or loop.

It answers every Target on ``<prefix>/<robot>/target`` the way pdq-server's hot path does
(busy-polling its FIFO channel, the compiled codec, one publish on the solution key),
but with a fixed configuration instead of a solve and no ticks, telemetry, queries or
superseding. The same paced client measured against it and against pdq-server, in one
invocation, tells the round trip of Zenoh and the operating system on this machine
(what no server code can go below) from what the server adds.

Run by the benchmark as ``python -m pdqik.bench.echo --robot FILE --listen EP
--stats-json PATH``; SIGTERM ends it and writes the statistics in the shape of
pdq-server's --stats-json (zeros where the echo has nothing to count).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import signal
import time
from pathlib import Path

import zenoh

from pdqik.common.statistics import EMPTY
from pdqik.proto import encoding
from pdqik.proto.keys import RobotKeys
from pdqik.proto.status import WireStatus
from pdqik.proto.transport import TransportOptions, open_from_options
from pdqik.server.core.layout import OUTPUT_EXTRA, OUTPUT_OFFSET
from pdqik.server.core.robot import load_robot
from pdqik.server.runtime.compiled_wire import WireCodec
from pdqik.server.runtime.idle_latency import DEFAULT_IDLE_LATENCY_US, IdleLatencyRequest, parse_idle_latency
from pdqik.server.runtime.telemetry import LatencyWindow

_mono = time.monotonic_ns


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m pdqik.bench.echo",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--robot", type=Path, required=True, help="robot file (its id and cables)")
    p.add_argument("--listen", required=True, help="loopback endpoint, e.g. tcp/127.0.0.1:7447")
    p.add_argument("--stats-json", type=Path, required=True, help="where to write the figures")
    p.add_argument("--prefix", default="pdq", help="key prefix (default %(default)s)")
    p.add_argument(
        "--idle-latency-us",
        type=parse_idle_latency,
        default=DEFAULT_IDLE_LATENCY_US,
        metavar="US|off",
        help="PM QoS request held while serving, as pdq-server's (default %(default)s)",
    )
    return p


def _stats(r2p: LatencyWindow, robot_id: str, counters: dict[str, int], run_s: float) -> dict:
    pct = r2p.total().as_dict()
    empty = EMPTY.as_dict()
    zeros = dict.fromkeys(
        ("superseded", "rejected", "missed", "missed_gc", "missed_solver", "missed_scheduling", "queries"), 0
    )
    return {
        "run_s": run_s,
        "ticks": 0,
        "ticks_skipped": 0,
        "phase_shifts": 0,
        "tick_lateness_us": empty,
        "gc": {
            "collections": 0,
            "total_ms": 0.0,
            "collections_in_loop": 0,
            "in_loop_ms": 0.0,
            "frozen_objects": 0,
        },
        "realtime": {},
        "robots": {
            robot_id: {
                "counters": {"received": counters["received"], "answered": counters["answered"], **zeros},
                "receive_to_publish_us": pct,
                "solve_time_us": empty,
            }
        },
    }


def main(argv: list[str] | None = None) -> int:
    """Serves echo replies until SIGTERM/SIGINT; returns 0."""
    args = _parser().parse_args(argv)
    robot = load_robot(args.robot)
    codec = WireCodec(robot)
    output = (ctypes.c_double * (2 * robot.n_sections + OUTPUT_EXTRA))()
    output[2 * robot.n_sections + OUTPUT_OFFSET["tip_dq"]] = 1.0  # tip orientation w: identity
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    keys = RobotKeys.for_robot(robot.robot_id, args.prefix)
    r2p = LatencyWindow(3600.0)
    counters = {"received": 0, "answered": 0}
    started = time.monotonic()
    with (
        IdleLatencyRequest(args.idle_latency_us) as idle,
        open_from_options(TransportOptions(role="server", listen=(args.listen,))) as session,
    ):
        targets = session.declare_subscriber(keys.target, zenoh.handlers.FifoChannel(1 << 16))
        put = session.declare_publisher(keys.solution, encoding=encoding.SOLUTION).put
        token = session.liveliness().declare_token(keys.alive)
        try_recv = targets.try_recv
        while not stop:
            sample = try_recv()
            if sample is None:
                continue
            receive_ns = _mono()
            counters["received"] += 1
            target = codec.decode_target(sample.payload.to_bytes())
            if target is None:
                continue  # the benchmark sends valid targets only
            put(
                codec.encode_solution(
                    output, target, (receive_ns, _mono(), WireStatus.OK, WireStatus.OK, 0.0, 1000.0, 0.0, 0.0)
                )
            )
            r2p.record_ns(_mono() - receive_ns)
            counters["answered"] += 1
        token.undeclare()
    stats = _stats(r2p, robot.robot_id, counters, time.monotonic() - started)
    stats["idle_latency"] = idle.report.as_dict()
    args.stats_json.write_text(json.dumps(stats, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
