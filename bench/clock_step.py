"""`pdq-bench attack --kind clock-step`: a 1 kHz client whose own clock misbehaves, against a real server.

Each scenario is a fresh client (its own id) streaming the paper's circle at 1 kHz with the
stamps of a clock that, after ``GOOD_S`` of good stamps, does one thing wrong:

* ``back-5ms``: the client's clock steps back by 5 ms and runs on from there;
* ``back-1s``: it steps back by 1 s;
* ``spike-1s``: one stamp lies 1 s in the future, the others are good;
* ``future-first``: the very first stamp lies 1 s in the future, the others are good.

What counts is how long the server keeps that client EXPIRED: the time from the fault to the
end of the run of EXPIRED answers it starts (``recovery_ms``; 0 when it starts none), and how many
answers were EXPIRED (before the fault and later than 1 s after it: the machine's own stalls).
Revision 3 of the contract bounds it by the floor's two windows (0.5 s); the target (issue 20) is
that the client is answered again within 1 s of good stamps.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import zenoh

from pdqik.bench.served import ServedRobot
from pdqik.common.clock import PeriodicSchedule
from pdqik.common.target_paths import make_path
from pdqik.proto import encoding
from pdqik.proto.codec import decode_solution, encode_target
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus

#: Good stamps before the fault, s (the first scenario's fault is its first stamp).
GOOD_S = 1.0
#: Streaming after the fault, s.
AFTER_S = 2.0
#: A client is answered again "at once" when it recovers within this, ms (the issue's target).
RECOVERY_TARGET_MS = 1000.0
#: An EXPIRED answer this soon after the fault is the fault's doing, ns.
FAULT_WINDOW_NS = 50_000_000
_S = 1_000_000_000


@dataclass(frozen=True, slots=True)
class ClockFault:
    """One way a client's clock goes wrong.

    Attributes:
        name: The scenario's name.
        offset_ns: Added to every stamp from the fault on (a step), ns.
        spike_ns: Added to the stamp at the fault only, ns.
        at_start: The fault is the first stamp (else after GOOD_S of good ones).
    """

    name: str
    offset_ns: int = 0
    spike_ns: int = 0
    at_start: bool = False

    def stamp(self, now_ns: int, tick: int, fault_tick: int) -> int:
        """The client's stamp of tick ``tick`` sent at ``now_ns`` (its true monotonic clock)."""
        if tick < fault_tick:
            return now_ns
        return now_ns + self.offset_ns + (self.spike_ns if tick == fault_tick else 0)


FAULTS = (
    ClockFault("back-5ms", offset_ns=-5_000_000),
    ClockFault("back-1s", offset_ns=-_S),
    ClockFault("spike-1s", spike_ns=_S),
    ClockFault("future-first", spike_ns=_S, at_start=True),
)


def run_fault(served: ServedRobot, fault: ClockFault, length_mm: float, rate_hz: float = 1000.0) -> dict:
    """Streams one scenario against ``served`` (the paper's circle for a robot of ``length_mm``) and
    returns its figures."""
    session = served.session()
    try:
        served.wait_alive(session)
        keys, client_id = served.keys, f"clock-{fault.name}"
        answers = session.declare_subscriber(keys.solution, zenoh.handlers.FifoChannel(1 << 16))
        pub = session.declare_publisher(
            keys.target,
            congestion_control=zenoh.CongestionControl.DROP,
            express=True,
            encoding=encoding.TARGET,
        )
        poses = make_path("circle", length_mm, step_mm=0.01).poses()
        fault_tick = 0 if fault.at_start else round(GOOD_S * rate_hz)
        total = fault_tick + round(AFTER_S * rate_hz)
        sched = PeriodicSchedule(rate_hz)
        sent_ns: dict[int, int] = {}
        for tick in range(total):
            sched.wait(200_000)
            now = time.monotonic_ns()
            x, y, z, *q = poses[tick % len(poses)]
            pose = Pose((float(x), float(y), float(z)), (float(q[0]), float(q[1]), float(q[2]), float(q[3])))
            pub.put(
                encode_target(keys.robot_id, tick + 1, pose, fault.stamp(now, tick, fault_tick), client_id)
            )
            sent_ns[tick + 1] = now
        time.sleep(0.3)
        return _figures(fault, _statuses(answers, client_id), sent_ns, fault_tick + 1)
    finally:
        session.close()


def _statuses(answers, client_id: str) -> dict[int, int]:
    """Status of each answered sequence of ``client_id``."""
    out: dict[int, int] = {}
    sample = answers.try_recv()
    while sample is not None:
        sol = decode_solution(sample.payload.to_bytes())
        if sol.client_id == client_id:
            out[sol.sequence] = sol.status
        sample = answers.try_recv()
    return out


def _figures(fault: ClockFault, statuses: dict[int, int], sent_ns: dict[int, int], fault_seq: int) -> dict:
    """The scenario's figures: the run of EXPIRED answers the fault starts (the first EXPIRED
    answer within FAULT_WINDOW_NS of the fault begins it, the first answer after it that is not
    EXPIRED ends it), and the EXPIRED answers before the fault and later than 1 s after it (what
    the machine's own stalls cost, for comparison)."""
    t0 = sent_ns[fault_seq]
    after = sorted((s, st) for s, st in statuses.items() if s >= fault_seq)
    first = next(
        (s for s, st in after if st == WireStatus.EXPIRED and sent_ns[s] - t0 <= FAULT_WINDOW_NS), None
    )
    recovery_ms = 0.0
    if first is not None:
        end = next((s for s, st in after if s > first and st != WireStatus.EXPIRED), None)
        recovery_ms = (sent_ns[end] - t0) / 1e6 if end is not None else math.inf
    late = [s for s, st in after if st == WireStatus.EXPIRED and sent_ns[s] - t0 > RECOVERY_TARGET_MS * 1e6]
    return {
        "fault": fault.name,
        "sent": len(sent_ns),
        "answered": len(statuses),
        "expired_before": sum(1 for s, st in statuses.items() if s < fault_seq and st == WireStatus.EXPIRED),
        "expired_after": sum(1 for _, st in after if st == WireStatus.EXPIRED),
        "expired_later_than_1s": len(late),
        "recovery_ms": recovery_ms,
        "recovered": recovery_ms <= RECOVERY_TARGET_MS,
        "statuses_after": _counts(st for _, st in after),
    }


def _counts(statuses) -> dict[str, int]:
    out: dict[str, int] = {}
    for st in statuses:
        name = WireStatus(st).name
        out[name] = out.get(name, 0) + 1
    return out


def run_clock_step(served: ServedRobot, length_mm: float) -> list[dict]:
    """Every scenario of FAULTS, one after the other, against one server."""
    return [run_fault(served, fault, length_mm) for fault in FAULTS]


def print_figures(fig: dict) -> None:
    """The scenarios' lines."""
    target = f"answered again within {RECOVERY_TARGET_MS:g} ms"
    print(f"pdq-bench attack --kind clock-step: the client's clock misbehaves (target: {target})")
    for f in fig["faults"]:
        ok = "yes" if f["recovered"] else "NO"
        print(
            f"  {f['fault']:>12}: recovered in {f['recovery_ms']:.0f} ms ({ok}); EXPIRED after it "
            f"{f['expired_after']} (later than 1 s: {f['expired_later_than_1s']}; before it: "
            f"{f['expired_before']}); sent {f['sent']}, answered {f['answered']}"
        )


def run_scenario(served: ServedRobot, length_mm: float, _args) -> dict:
    """`pdq-bench attack --kind clock-step` against ``served``."""
    return {"faults": run_clock_step(served, length_mm), "recovery_target_ms": RECOVERY_TARGET_MS}
