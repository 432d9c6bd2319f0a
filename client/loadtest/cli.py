"""`pdq-loadtest`: how far one server goes, with every target accounted for.

    pdq-loadtest --clients 5 --robots 5 --rate 1000 --seconds 10 --json out/load.json
    pdq-loadtest --ramp --rate 500 --seconds 5

It starts its own pdq-server on a free loopback port serving --robots copies of the paper's
robot (ids lt0, lt1, ...) and stops it at the end, or with --connect targets a server that runs
already (robot ids from --robot-ids). Each client runs in its own process with its own Zenoh
session and steers robot i mod N along the paper's circle at --rate. Per client and in total it
prints sent = answered + superseded + lost, the round trip p50/p99/p99.9/max, and the server's
own deadline figures. A client's "miss" column counts the DEADLINE_MISSED answers it received
(the server answered later than its deadline from receipt) and "exp" its EXPIRED ones (too old
when taken up, not solved): the same statuses as the server's "missed" and "expired"; the
server's figures are larger by the answers that did not reach these clients (lost, or those of
another client of the robot), which the "late answers" line counts.
--ramp raises the rate step by step until a step is not sustainable (see
the thresholds below) and reports the highest sustainable rate. Exits 1 when a step's
accounting does not close. --link-delay-ms D [--link-jitter-ms J] puts a delaying TCP forwarder
(pdqik.common.delay_link) between the clients and the server: every chunk delayed by D ms ± J ms
in each direction, order kept; the server's status is still read directly.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from pdqik.client.loadtest.runner import (
    OWN_SERVER_START_S,
    OwnServer,
    StatusWatch,
    miss_fraction,
    run_step,
)
from pdqik.common.cli import EXIT_FAILURE, EXIT_OK, add_standard_arguments, configure_logging
from pdqik.common.delay_link import DelayLink
from pdqik.common.link_shape import LinkError, add_link_arguments, link_shape_from_args
from pdqik.proto.zenoh_logging import init_zenoh_logging

MAX_SECONDS = 600.0
#: --connect takes loopback endpoints only (a load test must not hit a robot on the network),
#: over TCP or TLS.
LOOPBACK_PREFIXES = tuple(
    f"{proto}/{host}" for proto in ("tcp", "tls") for host in ("127.", "localhost:", "[::1]")
)
MAX_CLIENTS = 16
PAPER_LENGTH_MM = 165.0
PROGRAM = "pdq-loadtest"
_log = logging.getLogger("pdqik.client")


def build_parser() -> argparse.ArgumentParser:
    """Flags of `pdq-loadtest`."""
    p = argparse.ArgumentParser(
        prog=PROGRAM, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_standard_arguments(p)
    p.add_argument(
        "--clients",
        type=int,
        default=1,
        help=f"clients, each in its own process (1..{MAX_CLIENTS}, default 1)",
    )
    p.add_argument(
        "--rate", type=float, default=1000.0, help="targets per second per client, Hz (default 1000)"
    )
    p.add_argument(
        "--seconds", type=float, default=5.0, help=f"length of each step, s (<= {MAX_SECONDS:g}, default 5)"
    )
    p.add_argument(
        "--robots",
        type=int,
        default=1,
        help="robots the server serves; client i steers robot i mod N (default 1)",
    )
    p.add_argument(
        "--ramp",
        action="store_true",
        help="raise the rate by --ramp-factor per step until a step "
        "is not sustainable (see the thresholds below); report the highest sustainable rate",
    )
    p.add_argument("--ramp-factor", type=float, default=1.5, help="rate growth per ramp step (default 1.5)")
    p.add_argument("--ramp-steps", type=int, default=8, help="at most this many ramp steps (default 8)")
    p.add_argument(
        "--miss-threshold",
        type=float,
        default=0.001,
        help="sustainable while (DEADLINE_MISSED + EXPIRED answers + lost) / sent <= this "
        "(default 0.001 = 0.1%%)",
    )
    p.add_argument(
        "--superseded-threshold",
        type=float,
        default=0.01,
        help="... and superseded / sent <= this (default 0.01 = 1%%: the server answers "
        "nearly every target, not only the newest of a queue)",
    )
    p.add_argument(
        "--min-achieved",
        type=float,
        default=0.9,
        help="... and the clients sent at least this share of the asked rate (default 0.9)",
    )
    p.add_argument(
        "--connect",
        metavar="ENDPOINT",
        help="target an existing deployment at ENDPOINT (loopback "
        "only, e.g. tcp/127.0.0.1:7447 or tls/localhost:7447) instead of starting a server",
    )
    p.add_argument(
        "--zenoh-config",
        type=Path,
        metavar="FILE",
        help="with --connect: the clients' Zenoh JSON5 configuration (TLS certificates, user and "
        "password; see README, Secure deployment)",
    )
    p.add_argument("--robot-ids", nargs="+", help="with --connect: the robot ids to steer")
    p.add_argument(
        "--server-arg",
        action="append",
        default=[],
        metavar="ARG",
        help="extra argument for the started server, repeatable (e.g. --server-arg=--busy-hold-s=0)",
    )
    p.add_argument("--json", type=Path, metavar="PATH", help="write every step's figures as JSON to PATH")
    add_link_arguments(p)
    return p


def _check(args: argparse.Namespace) -> str | None:
    if not 1 <= args.clients <= MAX_CLIENTS:
        return f"--clients {args.clients} is outside 1..{MAX_CLIENTS}"
    if not (0 < args.seconds <= MAX_SECONDS) or not (0 < args.rate <= 20_000) or args.robots < 1:
        return "need 0 < --seconds <= 600, 0 < --rate <= 20000 Hz and --robots >= 1"
    if args.connect and not args.connect.startswith(LOOPBACK_PREFIXES):
        return f"--connect {args.connect!r}: only loopback endpoints are load-tested here"
    if args.connect and not args.robot_ids:
        return "--connect needs --robot-ids"
    return None


def print_step(step: dict) -> None:
    """The step's table: per client, then the total and the servers' own figures."""
    print(
        f"rate {step['rate_hz']:g} Hz x {step['seconds']:g} s   (sent = answered + superseded + lost: "
        f"{'closes' if step['accounting_closes'] else 'DOES NOT CLOSE'})"
    )
    print(
        f"  {'client':<8}{'robot':<8}{'sent':>8}{'answ':>8}{'supd':>7}{'lost':>6}{'miss':>6}{'exp':>5}"
        f"{'rt p50':>9}{'p99':>8}{'p99.9':>8}{'max':>9}"
    )
    rows = [(str(c["index"]), c["robot_id"], c["targets"], c["round_trip_us"]) for c in step["clients"]]
    rows.append(("total", "", step["targets"], step["round_trip_us"]))
    for name, robot, t, rt in rows:
        print(
            f"  {name:<8}{robot:<8}{t['sent']:>8}{t['answered']:>8}{t['superseded']:>7}{t['lost']:>6}"
            f"{t['missed']:>6}{t['expired']:>5}{rt['p50']:>9.0f}{rt['p99']:>8.0f}{rt['p999']:>8.0f}"
            f"{rt['max']:>9.0f}"
        )
    for rid, s in step["servers"].items():
        r2p = s["receive_to_publish_us"]
        print(
            f"  server {rid}: received {s['received']}, answered {s['answered']}, missed {s['missed']} "
            f"(expired {s['expired']}; gc {s['missed_gc']}, solver {s['missed_solver']}, scheduling "
            f"{s['missed_scheduling']}), receive-to-publish p50 {r2p['p50']:.0f} us p99 {r2p['p99']:.0f} us"
        )
    print(late_answers_line(step))


def late_answers_line(step: dict) -> str:
    """How the clients' "miss" and "exp" totals and the servers' "missed" and "expired" relate."""
    parts = []
    for name, key in (("DEADLINE_MISSED", "missed"), ("EXPIRED", "expired")):
        received = step["targets"].get(key, 0)
        counted = sum(s.get(key, 0) for s in step["servers"].values())
        rest = counted - received
        how = (
            f"{rest} did not reach these clients (lost, or another client's)"
            if rest >= 0
            else f"{-rest} more received than counted: the status reports bracket the step late"
        )
        parts.append(f"{name}: the clients received {received}, the server counted {counted}; {how}")
    return "  late answers: " + "; ".join(parts)


def print_link(link: dict) -> None:
    """The link asked for and the one-way delays it measured, each direction."""
    print(f"link: {link['delay_ms']:g} ms ± {link['jitter_ms']:g} ms one way, {link['cuts']} cuts")
    for name in ("up", "down"):
        d = link[name]["delay_ms"]
        if d["mean"] is not None:
            print(
                f"  {name}: one-way delay mean {d['mean']:.2f} ms, std {d['std']:.2f} ms, "
                f"p99 {d['p99']:.2f} ms"
            )


def judge_step(step: dict, args: argparse.Namespace) -> None:
    """Adds the step's achieved rate, superseded share and whether it was sustainable."""
    t = step["targets"]
    sent = max(1, t["sent"])
    step["miss_fraction"] = miss_fraction(step)
    step["superseded_fraction"] = t["superseded"] / sent
    step["achieved_hz"] = t["sent"] / (step["seconds"] * args.clients)
    step["sustainable"] = (
        step["miss_fraction"] <= args.miss_threshold
        and step["superseded_fraction"] <= args.superseded_threshold
        and step["achieved_hz"] >= args.min_achieved * step["rate_hz"]
    )
    print(
        f"  achieved {step['achieved_hz']:.0f} Hz per client of {step['rate_hz']:g}; late answers + lost "
        f"{100 * step['miss_fraction']:.3f} %, superseded {100 * step['superseded_fraction']:.2f} %: "
        f"{'sustainable' if step['sustainable'] else 'not sustainable'}"
    )


def _steps(args, endpoint: str, robot_ids: list[str], watch: StatusWatch) -> list[dict]:
    steps, rate = [], args.rate
    for _ in range(args.ramp_steps if args.ramp else 1):
        _log.info("step: %d clients x %g Hz x %g s", args.clients, rate, args.seconds)
        step = run_step(
            endpoint,
            robot_ids,
            args.clients,
            rate,
            args.seconds,
            total_length_mm=PAPER_LENGTH_MM,
            watch=watch,
            config_file=args.zenoh_config,
        )
        steps.append(step)
        print_step(step)
        judge_step(step, args)
        if not args.ramp or not step["sustainable"]:
            break
        rate *= args.ramp_factor
    return steps


def main(argv: list[str] | None = None) -> int:
    """Entry point of `pdq-loadtest`; returns the process exit code (pdqik.common.cli)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    configure_logging(args.log_level, PROGRAM)
    init_zenoh_logging()
    problem = _check(args)
    try:
        shape = link_shape_from_args(args)
    except LinkError as exc:
        problem = str(exc)
    if problem:
        parser.error(problem)  # exits with the usage and EXIT_USAGE
    server: OwnServer | None = None
    if args.connect:  # _check made sure that --robot-ids came with it
        endpoint, robot_ids = args.connect, args.robot_ids
    else:
        server = OwnServer(args.robots, max(1000.0, args.rate), args.server_arg)
        endpoint, robot_ids = server.endpoint, args.robot_ids or server.robot_ids
    link = DelayLink(endpoint, shape) if shape is not None else None
    # the server it starts itself may take a while to listen and serve on a loaded machine
    watch = StatusWatch(endpoint, robot_ids, args.zenoh_config, OWN_SERVER_START_S if server else None)
    try:
        if server:
            watch.wait_alive(OWN_SERVER_START_S)
        steps = _steps(args, link.endpoint if link else endpoint, robot_ids, watch)
    finally:
        watch.close()
        link_stats = link.stats() if link else None
        if link is not None:
            link.close()
        server_stats = server.stop() if server else {}
    if link_stats is not None:
        print_link(link_stats)
    ok = [s["rate_hz"] for s in steps if s["sustainable"]]
    report = {
        "steps": steps,
        "sustainable_rate_hz": max(ok) if ok else None,
        "server_stats": server_stats,
        "link": link_stats,
        **{k: steps[-1][k] for k in ("targets", "round_trip_us", "clients", "servers")},
    }
    if args.ramp:
        best = report["sustainable_rate_hz"]
        print(f"highest sustainable rate: {best:g} Hz per client" if best else "no step was sustainable")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=2, allow_nan=True))
    return EXIT_OK if all(s["accounting_closes"] for s in steps) else EXIT_FAILURE


if __name__ == "__main__":
    sys.exit(main())
