"""`pdq-bench attack`: one fault or hostile input against a real server while a 1 kHz client runs.

    pdq-bench attack --kind none|stop|payload|strings|queries|two-clients|stuck-peer|reading-peer
                     |clock-step|squat [--via-router] [--json PATH]

A pdq-server serves the paper's robot on a free loopback port (--via-router: in client mode through
a pdq-router on a free port, and the victims and the attacker too); one victim (two for
``two-clients``), pdq-haptic's loop on the circle in a process of its own, streams at 1 kHz.
After ``--before-s`` of normal running the attack runs (attacks.py says what each does), then
``--after-s`` more. Printed (and written with --json): the longest gap between the victim's
solutions during the attack, its force before and after, the ticks at which its force stepped
up (rose by more than its own motion explains: the stiffness times the command's step that
tick, plus the ramp's rate; none may), its whole-run accounting, the attacker's replies by
status, the attack's details (the stuck peer's counts), the server's counters and its loop's
tick lateness; for ``none``, ``stuck-peer`` and ``reading-peer``, the CPU each process used
during it (on a shared machine a saturated CPU and a stuck peer look alike: compare the three
in one session). ``clock-step`` (clock_step.py: a client whose own clock steps) and ``squat``
(squat.py: ids that never steer, then eight operators and a ninth) are scenarios of their own
against the same server.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import multiprocessing as mp
import queue
import tempfile
import time
from contextlib import ExitStack
from pathlib import Path

from pdqik.bench import clock_step, squat
from pdqik.bench.attacks import ATTACKS, Attacker
from pdqik.bench.errors import BenchError
from pdqik.bench.served import ServedRobot
from pdqik.bench.victim import VictimJob, run_victim
from pdqik.client.haptic.force import RENDERED_STATUSES
from pdqik.common.processes import free_loopback_port
from pdqik.proto.router_process import RouterProcess

DEFAULT_ROBOT = Path(__file__).resolve().parents[1] / "robots" / "paper3.toml"
#: The kinds that are scenarios of their own (a module with run_scenario and print_figures).
SCENARIOS = {"clock-step": clock_step, "squat": squat}
#: The longest gap between a 1 kHz client's solutions that an attack may cause, ms.
GAP_TARGET_MS = 20.0
#: Targets of the kinds that have their own (issue 20 for a stuck peer): the victim's longest
#: gap, ms, and the server loop's largest tick lateness, ms.
KIND_TARGETS = {"stuck-peer": {"gap_ms": 50.0, "tick_lateness_max_ms": 5.0}}
#: A victim's first ticks ramp its force in; the normal maximum is taken after them, s.
RAMP_SKIP_S = 0.5
#: A tick counts as above the normal maximum when it exceeds it by more than this, N (1 mN,
#: far below what a hand feels: numerical noise of a force that is ~0 on a reachable path).
FORCE_TOLERANCE_N = 0.001
#: Rounding allowed on top of a tick's step bound, N.
STEP_TOLERANCE_N = 1e-9


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of `pdq-bench attack`."""
    p.add_argument("--kind", choices=sorted((*ATTACKS, *SCENARIOS)), required=True, help="the attack")
    p.add_argument("--robot", type=Path, default=DEFAULT_ROBOT, help="robot file (default paper3)")
    p.add_argument("--before-s", type=float, default=2.0, help="normal running before the attack, s")
    p.add_argument("--after-s", type=float, default=3.0, help="running after the attack, s")
    p.add_argument("--stop-s", type=float, default=2.0, help="how long --kind stop stops the server, s")
    p.add_argument("--queries", type=int, default=2000, help="concurrent solve queries of --kind queries")
    p.add_argument(
        "--stuck-s",
        type=float,
        default=6.0,
        help="how long --kind stuck-peer stays stuck (and --kind none or reading-peer lasts), s",
    )
    p.add_argument(
        "--stuck-rate",
        type=float,
        default=500.0,
        help="info queries per second of the stuck (or reading) peer, Hz",
    )
    p.add_argument(
        "--via-router",
        action="store_true",
        help="run the server, the victims and the attacker in client mode through a pdq-router",
    )
    p.add_argument(
        "--squat-period-s", type=float, default=5.0, help="how often each squatter of --kind squat puts, s"
    )
    p.add_argument(
        "--beyond-mm",
        type=float,
        default=0.0,
        help="lift the victim's circle until it runs this far beyond the robot's reach, so that its "
        "spring pulls (a force to watch through the attack); 0 = the paper's reachable circle",
    )
    p.add_argument(
        "--server-arg",
        action="append",
        default=[],
        metavar="ARG",
        help="extra pdq-server argument, repeatable (e.g. --server-arg=--fifo-priority=10)",
    )
    p.add_argument("--json", type=Path, default=None, metavar="PATH", help="write the figures here")


def _gaps_ms(
    arrivals: list[tuple[int, int]],
    start_ns: int,
    end_ns: int,
    statuses: frozenset | None = RENDERED_STATUSES,
) -> float:
    """The longest gap between consecutive solutions of ``statuses`` (None: any) arriving in
    [start, end], ms, counting from start to the first and from the last to end."""
    times = [
        t for t, status in arrivals if (statuses is None or status in statuses) and start_ns <= t <= end_ns
    ]
    edges = [start_ns, *times, end_ns]
    return max(b - a for a, b in itertools.pairwise(edges)) / 1e6


def victim_figures(result: dict, attack: dict) -> dict:
    """What one victim saw: the gap during the attack, forces before and after, accounting."""
    start, end = attack["start_ns"], attack["end_ns"]
    ticks, forces = result["tick_ns"], result["forces_n"]
    first = ticks[0] if ticks else start
    before = [f for t, f in zip(ticks, forces, strict=True) if first + RAMP_SKIP_S * 1e9 <= t < start]
    after = [f for t, f in zip(ticks, forces, strict=True) if t >= start]
    normal_max = max(before, default=0.0)
    s = result["summary"]
    pairs = list(zip(ticks, forces, strict=True))
    gap = next((t for t, f in pairs if t >= start and f == 0.0), None)  # the first zero after the start
    resumed = [(t, f) for t, f in pairs if gap is not None and t > gap and f > 0.0]
    return {
        "client_id": result["client_id"],
        "longest_gap_ms": _gaps_ms(result["arrivals"], start, end + 500_000_000),
        # any status: the server answered at all (a gap of EXPIRED answers is the age rules', not
        # a server that stood still)
        "longest_answer_gap_ms": _gaps_ms(result["arrivals"], start, end + 500_000_000, None),
        "force_max_before_n": normal_max,
        "force_max_after_n": max(after, default=0.0),
        "ticks_over_normal_max_after": sum(1 for f in after if f > normal_max + FORCE_TOLERANCE_N),
        **_steps(result, start),
        "first_forces_after_n": [f for _, f in resumed[:5]],
        "ramp_after_ms": _ramp_ms(resumed, normal_max),
        "accounting": {k: s[k] for k in ("sent", "answered", "superseded", "rejected", "lost", "expired")},
        "others_answers_ignored": s["others_answers"],
        "force_mean_n": s["force_mean_n"],
        "ramp_ticks": s["ramp_ticks"],
        "round_trip_us": s["round_trip_us"],
    }


def _steps(result: dict, start_ns: int) -> dict:
    """The ticks from the attack on whose force rose more than the hand's own motion explains:
    rise > stiffness x the command's step that tick + the ramp's rise per tick (force.ForceSlew),
    and the largest excess over that bound, N."""
    bound = result["step_bound"]
    k, ramp = bound["stiffness_n_per_mm"], bound["rise_per_tick_n"]
    ticks, forces, steps = result["tick_ns"], result["forces_n"], result["command_step_mm"]
    excess = [
        forces[i] - forces[i - 1] - (k * steps[i] + ramp)
        for i in range(1, len(forces))
        if ticks[i] >= start_ns
    ]
    return {
        "ticks_with_a_step_after": sum(1 for e in excess if e > STEP_TOLERANCE_N),
        "largest_step_excess_n": max(excess, default=0.0),
        "step_bound": bound,
    }


def _lift(robot, args: argparse.Namespace) -> float:
    """How far to lift the paper's circle (radius 0.12 L at z = 0.9 L) so that it runs
    ``args.beyond_mm`` beyond the reach L, mm (0 when beyond_mm is 0)."""
    if args.beyond_mm <= 0.0:
        return 0.0
    length = robot.total_length_mm
    return math.sqrt((length + args.beyond_mm) ** 2 - (0.12 * length) ** 2) - 0.9 * length


def _ramp_ms(resumed: list[tuple[int, float]], normal_max: float) -> float | None:
    """From the first force after the attack's gap to the first within 1 % of the normal
    maximum, ms (None without a force)."""
    if not resumed or normal_max <= FORCE_TOLERANCE_N:
        return None
    first = resumed[0][0]
    full = next((t for t, f in resumed if f >= 0.99 * normal_max), resumed[-1][0])
    return (full - first) / 1e6


def _collect(results, count: int, timeout_s: float) -> list[dict]:
    out: list[dict] = []
    deadline = time.monotonic() + timeout_s
    while len(out) < count and time.monotonic() < deadline:
        try:
            out.append(results.get(timeout=0.5))
        except queue.Empty:
            continue
    if len(out) < count:
        raise BenchError(f"{count - len(out)} victim(s) sent no figures within {timeout_s:g} s")
    return out


def run_attack(args: argparse.Namespace) -> dict:
    """Starts the server and the victims, runs the attack, returns every figure."""
    from pdqik.server.core.robot import load_robot  # the robot file only: no solver is built here

    robot = load_robot(args.robot)
    victims = 2 if args.kind == "two-clients" else 1
    ctx = mp.get_context("spawn")
    with ExitStack() as stack:
        router = None
        if args.via_router:
            folder = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="pdq-attack-")))
            endpoint = f"tcp/127.0.0.1:{free_loopback_port()}"
            router = stack.enter_context(RouterProcess(endpoint, folder / "router.log"))
            router.wait_ready()
        served = stack.enter_context(
            ServedRobot(
                args.robot, robot.robot_id, list(args.server_arg), router=router.endpoint if router else None
            )
        )
        attacker = Attacker(served, args)
        try:
            ready, stop, results = [ctx.Event() for _ in range(victims)], ctx.Event(), ctx.Queue()
            job = VictimJob(
                served.endpoint, robot.robot_id, robot.total_length_mm, lift_mm=_lift(robot, args)
            )
            procs = [ctx.Process(target=run_victim, args=(job, r, stop, results)) for r in ready]
            for p in procs:
                p.start()
            for r in ready:
                if not r.wait(120.0):
                    raise BenchError("a victim did not start streaming within 120 s")
            time.sleep(args.before_s)
            attack = attacker.run(args.kind)
            time.sleep(args.after_s)
            stop.set()
            got = _collect(results, victims, 60.0)
            for p in procs:
                p.join(timeout=10.0)
        finally:
            attacker.close()
        server = served.stop()
    robot_stats = (server.get("robots") or {}).get(robot.robot_id, {})
    return {
        "kind": args.kind,
        "via_router": bool(args.via_router),
        "attack": attack,
        "victims": [victim_figures(r, attack) for r in got],
        "server_counters": robot_stats.get("counters", {}),
        "server_loop": {
            k: server.get(k, {}) for k in ("tick_lateness_us", "ticks_later_than_us", "nonblocking")
        },
        "gap_target_ms": KIND_TARGETS.get(args.kind, {}).get("gap_ms", GAP_TARGET_MS),
        "tick_lateness_target_ms": KIND_TARGETS.get(args.kind, {}).get("tick_lateness_max_ms"),
    }


def _print(fig: dict) -> None:
    a = fig["attack"]
    print(f"pdq-bench attack --kind {fig['kind']}: {a['description']}")
    print(f"  attacker's replies: {a['replies'] or 'none'}")
    for v in fig["victims"]:
        acc = v["accounting"]
        print(
            f"  victim {v['client_id']}: longest gap between its solutions {v['longest_gap_ms']:.1f} ms "
            f"(target < {fig['gap_target_ms']:g} ms; between answers of any status "
            f"{v['longest_answer_gap_ms']:.1f} ms); force max before {v['force_max_before_n']:.4f} N, "
            f"after {v['force_max_after_n']:.4f} N ({v['ticks_over_normal_max_after']} ticks above it "
            f"by more than {FORCE_TOLERANCE_N * 1000:g} mN); ticks whose force stepped up "
            f"{v['ticks_with_a_step_after']} (largest rise beyond the hand's motion and the ramp "
            f"{v['largest_step_excess_n'] * 1000:+.3f} mN)"
        )
        if v["ramp_after_ms"] is not None:
            first = ", ".join(f"{f:.4f}" for f in v["first_forces_after_n"])
            print(
                f"    after the gap the force ramped back in: {first} N ... "
                f"full in {v['ramp_after_ms']:.0f} ms"
            )
        print(
            f"    sent {acc['sent']}, answered {acc['answered']}, superseded {acc['superseded']}, rejected "
            f"{acc['rejected']}, lost {acc['lost']}, expired {acc['expired']}; others' answers ignored "
            f"{v['others_answers_ignored']}; force mean {v['force_mean_n']:.4f} N; "
            f"ramp ticks {v['ramp_ticks']}"
        )
    c = fig["server_counters"]
    keys = ("received", "answered", "superseded", "rejected", "expired", "too_large", "busy", "queries_busy")
    print("  server: " + ", ".join(f"{k} {c.get(k, 0)}" for k in keys))
    _print_loop(fig)
    stuck = a.get("details", {}).get("stuck_peer")
    if stuck:
        peer, down = stuck["peer"], stuck["link"]["down"]
        print(
            f"  stuck peer: sent {peer.get('sent')} info queries ({peer.get('rate_hz', 0):.0f}/s), got "
            f"{peer.get('replies')} replies and {peer.get('errors')} errors ({peer.get('timeouts')} more "
            f"timed out), {peer.get('ended')} ended; "
            f"its link delivered {down['bytes']} bytes towards it in {down['chunks']} chunks"
        )
    cpu = a.get("details", {}).get("cpu")
    if cpu:
        print(
            f"  CPU during the attack (CPUs used of {cpu['cpus']}): server {cpu['server_cpus']:.2f}, "
            + (f"stuck peer {cpu['stuck_peer_cpus']:.2f}, " if "stuck_peer_cpus" in cpu else "")
            + f"bench and its links {cpu['bench_cpus']:.2f}; machine busy {cpu['machine_busy_share']:.0%}, "
            f"stolen {cpu['machine_steal_share']:.0%}"
        )


def _print_loop(fig: dict) -> None:
    """The server loop's tick lateness (and its target, for the kinds that have one)."""
    loop = fig.get("server_loop") or {}
    tick = loop.get("tick_lateness_us") or {}
    if tick.get("max") is None:
        return
    target = fig.get("tick_lateness_target_ms")
    over = ", ".join(f"{k} us {n}" for k, n in (loop.get("ticks_later_than_us") or {}).items())
    print(
        f"  server loop: tick lateness p99 {tick['p99']:.0f} us, max {tick['max'] / 1000:.2f} ms"
        + (f" (target < {target:g} ms)" if target is not None else "")
        + (f"; ticks later than {over}" if over else "")
    )
    held = loop.get("nonblocking") or {}
    if held:
        print("  server's non-blocking hand-offs: " + ", ".join(f"{k} {v}" for k, v in held.items()))


def run_scenario(args: argparse.Namespace) -> dict:
    """One of SCENARIOS against a server of its own."""
    from pdqik.server.core.robot import load_robot

    robot = load_robot(args.robot)
    with ServedRobot(args.robot, robot.robot_id) as served:
        served.wait_serving()
        figures = SCENARIOS[args.kind].run_scenario(served, robot.total_length_mm, args)
        server = served.stop()
    robot_stats = (server.get("robots") or {}).get(robot.robot_id, {})
    return {"kind": args.kind, **figures, "server_counters": robot_stats.get("counters", {})}


def run(args: argparse.Namespace) -> int:
    """Entry point of the sub-command."""
    if args.kind in SCENARIOS:
        figures = run_scenario(args)
        SCENARIOS[args.kind].print_figures(figures)
    else:
        figures = run_attack(args)
        _print(figures)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(figures, indent=2) + "\n", encoding="utf-8")
    return 0
