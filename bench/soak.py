"""`pdq-bench soak`: the real server and client processes at 1 kHz for minutes.

    pdq-bench soak --minutes N [--warmup-s S] [--json PATH]

pdq-server (the paper's robot) listens on a free loopback port; the stream client
(stream_client.py, a process of its own) streams the paper's circle at 1 kHz to it. The RSS,
open file descriptors and threads of both (from /proc) are taken when the stream starts,
after --warmup-s and at the end; a progress line comes every PROGRESS_EVERY_S from the
server's status. Printed (and written with --json): the client's sent, answered, superseded,
rejected, lost and deadline misses, the server's counters, and the resources with their
growth after the warm-up, against the targets of a quiet machine (TARGETS). Exit code 0 when
the accounting closes (sent = answered + superseded + rejected + lost), else 1.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import zenoh

from pdqik.bench.errors import BenchError
from pdqik.bench.figures import write_figures
from pdqik.bench.proc_stats import sample
from pdqik.bench.served import ServedRobot
from pdqik.bench.stream_process import StreamProcess
from pdqik.proto.messages import decode_server_status

DEFAULT_ROBOT = Path(__file__).resolve().parents[1] / "robots" / "paper3.toml"
MAX_MINUTES = 24 * 60.0
PROGRESS_EVERY_S = 10.0
#: The targets of a soak on a quiet machine (issue 14).
TARGETS = {"lost": 0, "missed_fraction": 0.001, "server_rss_growth_mb": 2.0}
#: The warm-up by default: a tenth of the run, at most this long, s.
MAX_DEFAULT_WARMUP_S = 30.0


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of `pdq-bench soak`."""
    p.add_argument(
        "--minutes", type=float, required=True, help=f"length of the run, min (0 < N <= {MAX_MINUTES:g})"
    )
    p.add_argument(
        "--warmup-s",
        type=float,
        default=None,
        help=f"when the 'after warm-up' resources are taken, s from the stream's start (default: a "
        f"tenth of the run, at most {MAX_DEFAULT_WARMUP_S:g} s)",
    )
    p.add_argument("--robot", type=Path, default=DEFAULT_ROBOT, help="robot file (default paper3)")
    p.add_argument("--json", type=Path, default=None, metavar="PATH", help="write the figures here")


def _resources(server: ServedRobot, client: StreamProcess) -> dict:
    return {"server": sample(server.proc.pid).as_dict(), "client": sample(client.proc.pid).as_dict()}


class _Progress:
    """The newest ServerStatus, and a line on stderr every PROGRESS_EVERY_S."""

    def __init__(self, session: zenoh.Session, served: ServedRobot, total_s: float) -> None:
        self._sub = session.declare_subscriber(served.keys.status, zenoh.handlers.RingChannel(4))
        self._served, self._total_s = served, total_s
        self._next_s = PROGRESS_EVERY_S

    def tick(self, elapsed_s: float) -> None:
        """Prints the line when due."""
        if elapsed_s < self._next_s:
            return
        self._next_s += PROGRESS_EVERY_S
        sample_ = self._sub.try_recv()
        latest = None
        while sample_ is not None:
            latest, sample_ = sample_, self._sub.try_recv()
        counters = ""
        if latest is not None:
            s = decode_server_status(latest.payload.to_bytes())
            counters = f": server received {s.received}, answered {s.answered}, missed {s.missed}"
        rss = sample(self._served.proc.pid).rss_kb / 1024.0
        print(
            f"  soak {elapsed_s / 60:5.2f} / {self._total_s / 60:g} min{counters}; server RSS {rss:.1f} MB",
            file=sys.stderr,
            flush=True,
        )


def run_soak(args: argparse.Namespace) -> dict:
    """Runs the soak; returns every figure."""
    from pdqik.server.core.robot import load_robot  # the robot file only

    if not 0.0 < args.minutes <= MAX_MINUTES:
        raise BenchError(f"--minutes {args.minutes:g}: allowed 0 < N <= {MAX_MINUTES:g}")
    total_s = args.minutes * 60.0
    warmup_s = args.warmup_s if args.warmup_s is not None else min(MAX_DEFAULT_WARMUP_S, total_s / 10.0)
    if not 0.0 <= warmup_s < total_s:
        raise BenchError(f"--warmup-s {warmup_s:g}: allowed 0 <= S < the run ({total_s:g} s)")
    robot_id = load_robot(args.robot).robot_id
    with (
        tempfile.TemporaryDirectory(prefix="pdq-soak-") as tmp,
        ServedRobot(args.robot, robot_id) as server,
        server.session() as session,  # opened before the first look: its link is counted throughout
    ):
        client = StreamProcess(server.endpoint, Path(tmp), "soak", ["--seconds", f"{total_s + 60.0:g}"])
        client.wait_streaming()
        resources = {"start": _resources(server, client)}
        progress = _Progress(session, server, total_s)
        start = time.monotonic()
        while (elapsed := time.monotonic() - start) < total_s:
            if "after_warmup" not in resources and elapsed >= warmup_s:
                resources["after_warmup"] = _resources(server, client)
            progress.tick(elapsed)
            time.sleep(0.05)
        resources.setdefault("after_warmup", _resources(server, client))
        resources["end"] = _resources(server, client)
        got = client.stop()
        stats = server.stop()
    return _figures(got, stats, resources, robot_id, total_s, warmup_s)


def _figures(got: dict, stats: dict, resources: dict, robot_id: str, total_s: float, warmup_s: float) -> dict:
    acc = got["accounting"]
    sent = max(1, acc["sent"])
    warm, end = resources["after_warmup"], resources["end"]
    growth = {
        who: {
            "rss_mb": end[who]["rss_mb"] - warm[who]["rss_mb"],
            "fds": end[who]["fds"] - warm[who]["fds"],
            "threads": end[who]["threads"] - warm[who]["threads"],
        }
        for who in ("server", "client")
    }
    closes = acc["sent"] == acc["answered"] + acc["superseded"] + acc["rejected"] + acc["lost"]
    missed_fraction = got["missed"] / sent
    return {
        "seconds": total_s,
        "warmup_s": warmup_s,
        "client": {
            **acc,
            "missed": got["missed"],
            "expired": got["expired"],
            "round_trip_us": got["round_trip_us"],
        },
        "missed_fraction": missed_fraction,
        "superseded_fraction": acc["superseded"] / sent,
        "accounting_closes": closes,
        "server_counters": (stats.get("robots") or {}).get(robot_id, {}).get("counters", {}),
        "resources": resources,
        "growth_after_warmup": growth,
        "targets": TARGETS,
        "targets_met": {
            "lost": acc["lost"] <= TARGETS["lost"],
            "missed_fraction": missed_fraction <= TARGETS["missed_fraction"],
            "server_rss_growth_mb": growth["server"]["rss_mb"] < TARGETS["server_rss_growth_mb"],
            # Zenoh's runtime starts and ends worker threads as it goes: fewer is no leak
            "threads_and_fds_not_grown": all(g["fds"] <= 0 and g["threads"] <= 0 for g in growth.values()),
        },
    }


def _print(fig: dict) -> None:
    c = fig["client"]
    print(f"pdq-bench soak: {fig['seconds'] / 60:g} min at 1 kHz, server and client processes")
    print(
        f"  client: sent {c['sent']}, answered {c['answered']}, superseded {c['superseded']} "
        f"({100 * fig['superseded_fraction']:.2f} %), rejected {c['rejected']}, lost {c['lost']}, "
        f"missed {c['missed']} ({100 * fig['missed_fraction']:.3f} %), expired {c['expired']}; accounting "
        f"{'closes' if fig['accounting_closes'] else 'DOES NOT CLOSE'}"
    )
    rt = c["round_trip_us"]
    print(f"  round trip p50 {rt['p50']:.0f} us, p99 {rt['p99']:.0f} us, max {rt['max']:.0f} us")
    print(f"  {'':8}{'RSS MB start':>13}{'warm-up':>9}{'end':>8}{'fds':>12}{'threads':>12}")
    for who in ("server", "client"):
        r = [fig["resources"][k][who] for k in ("start", "after_warmup", "end")]
        fds = "/".join(str(x["fds"]) for x in r)
        threads = "/".join(str(x["threads"]) for x in r)
        rss = f"{r[0]['rss_mb']:>13.1f}{r[1]['rss_mb']:>9.1f}{r[2]['rss_mb']:>8.1f}"
        print(f"  {who:<8}{rss}{fds:>12}{threads:>12}")
    g = fig["growth_after_warmup"]["server"]
    print(
        f"  server after warm-up: RSS {g['rss_mb']:+.2f} MB, fds {g['fds']:+d}, threads {g['threads']:+d}; "
        f"targets met: {', '.join(f'{k} {v}' for k, v in fig['targets_met'].items())}"
    )


def run(args: argparse.Namespace) -> int:
    """Entry point of the sub-command: 0 when the accounting closes."""
    fig = run_soak(args)
    _print(fig)
    write_figures(args.json, fig)
    return 0 if fig["accounting_closes"] else 1
