"""What `pdq-bench capacity` prints: a header, one block per step, the largest N per layout."""

from __future__ import annotations

import argparse


def _us(value: float | None) -> str:
    return f"{value:.0f}" if value is not None else "n/a"


def _statuses(statuses: dict[str, int]) -> str:
    total = max(1, sum(statuses.values()))
    return ", ".join(
        f"{name} {100 * n / total:.1f} %" for name, n in sorted(statuses.items(), key=lambda kv: -kv[1])
    )


def print_header(
    args: argparse.Namespace, layouts: tuple[str, ...], load: tuple[float, float, float]
) -> None:
    """The run's settings and the machine's load average before it."""
    print(
        f"pdq-bench capacity: {args.robot.stem} copies at {args.rate:g} Hz each, {args.seconds:g} s per "
        f"step, layout {' and '.join(layouts)}, robots {','.join(map(str, args.robots))} "
        f"(in {args.phases} phase(s) per period); holds while misses + lost <= "
        f"{100 * args.miss_threshold:g} % and superseded <= {100 * args.superseded_threshold:g} %"
    )
    print(f"  load average before: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}", flush=True)


def print_step(step: dict) -> None:
    """One step: fates, round trip, who used the CPU, verdict."""
    t, s, g, m = step["targets"], step["server"], step["generator"], step["machine"]
    rt, r2p = step["round_trip_us"], s["receive_to_publish_us"]
    verdict = "holds" if step["holds"] else "fails: " + "; ".join(step["why_not"])
    causes = ", ".join(f"{k} {v}" for k, v in s["missed_by_cause"].items())
    roles = ", ".join(f"{role} {c:.2f}" for role, c in s["cores"].items() if c is not None)
    print(
        f"{step['layout']} x {step['robots']}: {verdict}\n"
        f"  targets: sent {t['sent']}, answered {t['answered']}, superseded {t['superseded']} "
        f"({100 * step['superseded_fraction']:.2f} %), rejected {t['rejected']}, lost {t['lost']}, "
        f"missed {t['missed']} (expired {t['expired']}; {100 * step['miss_fraction']:.3f} % with lost), "
        f"skipped slots {t['skipped']}; answers {_statuses(step['statuses'])}; accounting "
        f"{'closes' if step['closes'] else 'DOES NOT CLOSE'}, "
        f"server counters {'agree' if step['consistent'] else 'DISAGREE'}\n"
        f"  round trip p50 {_us(rt['p50'])} us, p99 {_us(rt['p99'])} us (worst robot p99 "
        f"{_us(step['worst_robot_p99_us'])} us); server receive-to-publish p50 {_us(r2p['p50'])} us, "
        f"p99 {_us(r2p['p99'])} us; server misses by cause: {causes}\n"
        f"  server: {_us(s['cpu_us_per_answer'])} us CPU per answer, {s['cores_total']:.2f} cores "
        f"({roles}); generator: {g['sender_us_per_target']:.1f} us per Target sending, "
        f"{g['process_us_per_target']:.1f} us all threads, {g['cpu_share_cores']:.2f} cores; machine: "
        f"{m['busy_cores']:.2f} of {m['cpus']} cores busy ({max(0.0, m['other_cores']):.2f} by other "
        f"processes), {m['steal_cores']:.2f} stolen, load "
        f"{m['loadavg_before'][0]:.2f} -> {m['loadavg_after'][0]:.2f}",
        flush=True,
    )


def print_summary(figures: dict) -> None:
    """The largest N that held, per layout."""
    for layout, largest in figures["largest_holding"].items():
        if largest is None:
            print(f"largest N that holds, {layout}: none (not even the first step)")
        else:
            print(f"largest N that holds, {layout}: {largest} robots")
