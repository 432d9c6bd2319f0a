"""What `pdq-bench loop` prints: a run's figures as text, and the echo comparison's summary.

A run's report is a header (robot, rate, length, load average, idle-latency request), one row
per latency figure, the link when there is one, the accounting of the targets and of the
server, and the late ticks (none for the echo process). ``--compare-echo`` adds the two runs
side by side and what the server adds to the round trip.
"""

from __future__ import annotations

from pdqik.bench.figures import side_by_side


def _row(name: str, p: dict) -> str:
    """One latency figure as a row.

    Args:
        name: The figure's label.
        p: Its percentiles (``p50``, ``p99``, ``p999``, ``max``, ``count``), us.

    Returns:
        The row, or "no samples" after the label when ``count`` is 0 or missing.
    """
    if not p.get("count"):
        return f"  {name:<22} no samples"
    return (
        f"  {name:<22} p50 {p['p50']:8.1f}  p99 {p['p99']:8.1f}  p99.9 {p['p999']:8.1f}  "
        f"max {p['max']:9.1f}  (n={p['count']})"
    )


def _idle_text(idle: dict) -> str:
    """What became of the idle-latency (PM QoS) request.

    Args:
        idle: The run's ``idle_latency`` figures (``requested_us``, ``granted``); may be empty.

    Returns:
        Not requested, held to the requested latency, or refused.
    """
    if not idle or idle.get("requested_us") is None:
        return "idle latency not requested"
    if idle.get("granted"):
        return f"idle CPUs held to {idle['requested_us']} us"
    return f"idle latency {idle['requested_us']} us refused"


def report(r: dict) -> str:
    """One run's figures as text.

    Args:
        r: The run's figures, as `pdq-bench loop` measures them (and writes to its JSON).

    Returns:
        The report, lines joined by newlines (no trailing newline).
    """
    t, c, srv = r["targets"], r["server"]["counters"], r["server"]
    miss_pct = 100.0 * t["missed"] / t["sent"] if t["sent"] else 0.0
    return "\n".join(
        [
            f"pdq-bench loop: {r['robot']} at {r['rate_hz']:g} Hz for {r['seconds']:g} s "
            f"(load avg before {r['machine']['loadavg_before'][0]:.2f}, after "
            f"{r['machine']['loadavg_after'][0]:.2f}, {r['machine']['cpus']} CPUs; "
            f"{_idle_text(r['idle_latency'])})",
            "  latency, us",
            _row("tick lateness", r["tick_lateness_us"]),
            _row("receive-to-publish", r["receive_to_publish_us"]),
            _row("round trip (client)", r["round_trip_us"]),
            _row("solve time", r["solve_time_us"]),
            *_link_lines(r.get("link")),
            f"  targets: sent {t['sent']}, answered {t['answered']}, superseded {t['superseded']}, "
            f"rejected {t['rejected']}, lost {t['lost']}, missed {t['missed']} ({miss_pct:.3f} %)",
            f"  server: received {c['received']}, answered {c['answered']}, superseded "
            f"{c['superseded']}, rejected {c['rejected']} (priming targets included)",
            f"  server misses by cause: gc {c['missed_gc']}, solver {c['missed_solver']}, "
            f"scheduling {c['missed_scheduling']}; ticks {srv['ticks']}, skipped "
            f"{srv['ticks_skipped']}, phase shifts {srv['phase_shifts']}; "
            f"gc runs in the loop {srv['gc']['collections_in_loop']} "
            f"({srv['gc']['in_loop_ms']:.2f} ms); server stopped in {srv['stop_s']:.2f} s "
            f"(exit {srv['exit_code']})",
            *_late_lines(r),
        ]
    )


def _link_lines(link: dict | None) -> list[str]:
    """The link asked for and what it measured.

    Args:
        link: The DelayLink's figures (asked-for delay and jitter, cuts, and the measured
            one-way delays ``up`` and ``down``), or None without a link.

    Returns:
        The lines; none without a link, no line for a direction without a measured delay.
    """
    if not link:
        return []
    lines = [f"  link: {link['delay_ms']:g} ms ± {link['jitter_ms']:g} ms one way, {link['cuts']} cuts"]
    for name in ("up", "down"):
        d = link[name]["delay_ms"]
        if d["mean"] is not None:
            lines.append(
                f"    {name}: one-way delay mean {d['mean']:.2f} ms, std {d['std']:.2f} ms, "
                f"p99 {d['p99']:.2f} ms, max {d['max']:.2f} ms"
            )
    return lines


def _late_lines(r: dict) -> list[str]:
    """Late ticks by threshold and by what the loop did before them.

    Args:
        r: The run's figures (``ticks_later_than_us``, ``late_ticks`` and
            ``tick_lateness_serving_us`` of the server's statistics).

    Returns:
        The lines; none when the figures are missing (the echo process has no loop).
    """
    over, late = r.get("ticks_later_than_us") or {}, r.get("late_ticks") or {}
    if not over or not late:
        return []
    serving = r.get("tick_lateness_serving_us") or {}
    return [
        "  ticks later than: "
        + ", ".join(f"{t} us {n}" for t, n in over.items())
        + (
            f"; while serving p99 {serving['p99']:.1f} us (n={serving['count']})"
            if serving.get("count")
            else ""
        ),
        f"  ticks later than {late['threshold_us']:g} us, after: an answer "
        f"{late['after_answer']}, an empty poll (thread held off the CPU or the GIL) "
        f"{late['after_empty_poll']}, a wait {late['after_wait']}, a tick {late['after_tick']}",
    ]


def echo_report(c: dict) -> str:
    """The ``--compare-echo`` comparison as text: both runs side by side and what the server adds.

    Args:
        c: The comparison: ``echo`` and ``server`` (each a run's figures), ``machine`` and
            ``round_trip_added_by_server_us`` (``p50``, ``p99``).

    Returns:
        The summary, lines joined by newlines (no trailing newline).
    """
    echo, server, m, added = c["echo"], c["server"], c["machine"], c["round_trip_added_by_server_us"]
    return "\n".join(
        [
            f"pdq-bench loop --compare-echo: {echo['robot']} at {echo['rate_hz']:g} Hz, "
            f"{echo['seconds']:g} s each, the echo process (no solver, no loop) then pdq-server "
            f"(load avg before {m['loadavg_before'][0]:.2f}, after {m['loadavg_after'][0]:.2f}, "
            f"{m['cpus']} CPUs)",
            *side_by_side(echo, server, ("echo", "server")),
            f"  the server adds {added['p50']:.1f} us to the round trip at p50 and "
            f"{added['p99']:.1f} us at p99; the echo's round trip is the floor of this machine",
        ]
    )
