"""The load of `pdq-bench capacity`: N robots steered at R Hz from one thread and one Zenoh session.

No thread per robot: one paced sender puts each robot's next Target (capacity_targets.py,
encoded ahead but for sequence and send time) when its slot comes, and one receive path per
robot, a Zenoh callback, does nothing but stamp and keep each answer's bytes (decoded after the
run, capacity_accounting.py). The robots are sent in ``phases`` groups spread evenly over the
period (1: all at its start, back to back; N: robot i at i/N of it, the way independent haptic
devices arrive); a slot more than a period late is skipped and counted (the generator did not
keep up), never sent late in a burst.

The sender never spins: it sleeps to the next phase (a spinning generator would take the CPU
the server needs on a small machine) and sends every slot that is due when it wakes, each with
its own send time. A wake-up is what costs: measured on the loaded 2-vCPU machine, 36 us of CPU
per wake-up, 17 us for the first put after it and 5 us for each further one, so that one phase
costs about 8 us per Target at 10 robots and N phases about 50. Its own cost is measured: the
sender thread's CPU time per Target, and the whole process's (Zenoh's threads and the receive
callbacks included) over the run.
"""

from __future__ import annotations

import os
import resource
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import zenoh
from google.protobuf.message import DecodeError

from pdqik.bench.capacity_targets import TargetStream, epoch_now
from pdqik.bench.errors import BenchError
from pdqik.client.connection import SETTLED_STATUSES
from pdqik.common.statistics import LatencyHistogram
from pdqik.proto import encoding
from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.keys import RobotKeys, alive_wildcard
from pdqik.proto.pose import Pose
from pdqik.proto.status import wire_status
from pdqik.proto.transport import TransportOptions, open_from_options

_mono = time.monotonic_ns
#: Closed-loop Targets per robot at least before a run, so that every route exists when it starts.
PRIME_TARGETS = 3
PRIME_TIMEOUT_S = 60.0
#: A priming Target without an answer after this long is followed by another, s.
PRIME_RESEND_S = 0.5
#: How long answers in flight are waited for after the last Target, s.
DRAIN_S = 0.5
_ERROR_CAPACITY = 1 << 16


@dataclass
class RobotLog:
    """What one robot was sent and what came back (raw, decoded after the run).

    Attributes:
        robot_id: The robot.
        client_id: The client id its Targets carry.
        first_sequence: The first measured sequence (the priming ones come before it).
        sent: Measured Targets sent (sequences first_sequence .. first_sequence + sent - 1).
        skipped: Slots skipped because the sender was more than a period late.
        primed: Priming Targets sent before the measured ones (sequences just below first_sequence).
        solutions: (receive ns, bytes) of every Solution on the robot's key, priming included.
        errors: Bytes of every ErrorReply on the robot's key.
    """

    robot_id: str
    client_id: str
    first_sequence: int = 0
    sent: int = 0
    skipped: int = 0
    primed: int = 0
    solutions: list[tuple[int, bytes]] = field(default_factory=list)
    errors: list[bytes] = field(default_factory=list)


@dataclass(frozen=True, slots=True)
class GeneratorCost:
    """The generator's own cost over a run.

    Attributes:
        wall_s: From the first slot to the end of the drain, s.
        sender_cpu_s: CPU time of the sender thread (encode and put), s.
        process_cpu_s: CPU time of the whole generator process (every thread), s.
        targets: Targets sent.
        answers: Solutions received.
        send_lateness_us: Percentiles of how late each wake-up of the sender was, us.
        fifo: How the sender's SCHED_FIFO went ("off", "granted P" or why it was refused).
    """

    wall_s: float
    sender_cpu_s: float
    process_cpu_s: float
    targets: int
    answers: int
    send_lateness_us: dict
    fifo: str = "off"

    def as_dict(self) -> dict:
        """Its figures, with the costs per Target (us) and the share of one core."""
        per = max(1, self.targets)
        return {
            "wall_s": self.wall_s,
            "sender_cpu_s": self.sender_cpu_s,
            "process_cpu_s": self.process_cpu_s,
            "targets": self.targets,
            "answers": self.answers,
            "sender_us_per_target": 1e6 * self.sender_cpu_s / per,
            "process_us_per_target": 1e6 * self.process_cpu_s / per,
            "cpu_share_cores": self.process_cpu_s / self.wall_s if self.wall_s > 0 else 0.0,
            "send_lateness_us": self.send_lateness_us,
            "fifo": self.fifo,
        }


def _process_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


class Generator:
    """One Zenoh session steering ``robot_ids`` at ``rate_hz`` each (close it).

    Args:
        endpoint: Where the deployment listens (a server or a router), loopback.
        robot_ids: The robots, one client each (ids ``cap<i>``).
        poses: The path every robot follows (robot i starts i points along it).
        rate_hz: Targets per second and robot.
        phases: Groups of robots sent at evenly spaced moments of the period (1..N; 1: all at
            its start).
        prefix: Key prefix.
        open_timeout_s: How long to wait for something to listen on ``endpoint``, s.
    """

    def __init__(
        self,
        endpoint: str,
        robot_ids: Sequence[str],
        poses: Sequence[Pose],
        rate_hz: float,
        *,
        phases: int = 1,
        prefix: str = "pdq",
        open_timeout_s: float = 10.0,
    ) -> None:
        if not robot_ids or not rate_hz > 0 or phases < 1:
            raise BenchError(
                f"need a robot, a rate > 0 Hz and phases >= 1 (got {len(robot_ids)}, {rate_hz}, {phases})"
            )
        self.period_ns = round(1e9 / rate_hz)
        self.phases = min(phases, len(robot_ids))
        n, k = len(robot_ids), self.phases
        # robot r's offset in the period: its phase (r * k // n) times the phase's length
        self.offsets_ns = [(r * k // n) * (self.period_ns // k) for r in range(n)]
        epoch = epoch_now()
        self.streams = [
            TargetStream(rid, f"cap{i}", [*poses[i:], *poses[:i]], epoch) for i, rid in enumerate(robot_ids)
        ]
        self.logs = [RobotLog(rid, s.client_id) for rid, s in zip(robot_ids, self.streams, strict=True)]
        transport = TransportOptions(role="client", mode="client", connect=(endpoint,))
        self.session = open_from_options(transport, timeout_s=open_timeout_s)
        self._prefix = prefix
        self._keys = [RobotKeys.for_robot(rid, prefix) for rid in robot_ids]
        self._publishers = [
            self.session.declare_publisher(
                k.target,
                express=True,
                congestion_control=zenoh.CongestionControl.DROP,
                encoding=encoding.TARGET,
            )
            for k in self._keys
        ]
        self._subscribers = [
            self.session.declare_subscriber(k.solution, _stamper(log.solutions))
            for k, log in zip(self._keys, self.logs, strict=True)
        ]
        self._errors = [
            self.session.declare_subscriber(k.error, zenoh.handlers.FifoChannel(_ERROR_CAPACITY))
            for k in self._keys
        ]
        self._answered_at_send = [-1] * len(self.logs)  # priming: answers when its last Target went

    def wait_alive(self, timeout_s: float, still_running=lambda: True) -> None:
        """Waits for every robot's liveliness token.

        Raises:
            BenchError: some robot is not served within ``timeout_s`` (or ``still_running`` turned False).
        """
        waiting = {k.alive for k in self._keys}
        alive = self.session.liveliness().declare_subscriber(
            alive_wildcard(self._prefix), zenoh.handlers.FifoChannel(1024), history=True
        )
        deadline = time.monotonic() + timeout_s
        try:
            while waiting and time.monotonic() < deadline and still_running():
                sample = alive.try_recv()
                if sample is None:
                    time.sleep(0.01)
                elif sample.kind == zenoh.SampleKind.PUT:
                    waiting.discard(str(sample.key_expr))
        finally:
            alive.undeclare()
        if waiting:
            raise BenchError(f"not served within {timeout_s:g} s: {', '.join(sorted(waiting))}")

    def prime(self) -> None:
        """Closed-loop Targets along the path until every robot answered PRIME_TARGETS of them and
        has settled on it (its last answer OK, AT_BOUND or UNREACHABLE: it has arrived from
        where it started, not LIMITED by its motion limits), so that the run measures tracking
        and every route exists. One Target in flight per robot, sent again after PRIME_RESEND_S
        without an answer; each RobotLog counts its priming Targets in ``primed``.

        Raises:
            BenchError: a robot did not settle within PRIME_TIMEOUT_S.
        """
        deadline = time.monotonic() + PRIME_TIMEOUT_S
        resend_at = [0.0] * len(self.logs)
        waiting = set(range(len(self.logs)))
        while waiting:
            now = time.monotonic()
            if now > deadline:
                names = ", ".join(self.logs[i].robot_id for i in sorted(waiting))
                raise BenchError(f"{names}: not settled on the path within {PRIME_TIMEOUT_S:g} s")
            for i in sorted(waiting):
                log = self.logs[i]
                answered = len(log.solutions)
                if answered > self._answered_at_send[i] and answered >= PRIME_TARGETS and _settled(log):
                    waiting.discard(i)
                elif answered > self._answered_at_send[i] or now >= resend_at[i]:
                    self._publishers[i].put(self.streams[i].next(_mono()))
                    log.primed += 1
                    self._answered_at_send[i], resend_at[i] = answered, now + PRIME_RESEND_S
            time.sleep(0.0005)

    def run(self, seconds: float, fifo_priority: int = 0) -> GeneratorCost:
        """Streams every robot at the rate for ``seconds``, then waits DRAIN_S for answers.

        Args:
            seconds: How long, s.
            fifo_priority: Run the sender (this thread) under SCHED_FIFO at this priority
                while it sends (0: not); asked for, not required (GeneratorCost.fifo says).
        """
        n, per_robot = len(self.streams), max(1, round(seconds * 1e9 / self.period_ns))
        for stream, log in zip(self.streams, self.logs, strict=True):
            stream.check_room(per_robot)
            log.first_sequence = stream.next_sequence
        answers_before = sum(len(log.solutions) for log in self.logs)
        cpu0, thread0 = _process_cpu_s(), time.thread_time_ns()
        fifo = _fifo(fifo_priority)
        start = _mono() + self.period_ns
        try:
            lateness = self._send_all(start, n * per_robot)
        finally:
            if fifo_priority:
                _fifo(0)
        sender_cpu_ns = time.thread_time_ns() - thread0
        time.sleep(DRAIN_S)
        wall_s = (_mono() - start) / 1e9
        for log, errors in zip(self.logs, self._errors, strict=True):
            log.errors.extend(s.payload.to_bytes() for s in iter(errors.try_recv, None))
        return GeneratorCost(
            wall_s=wall_s,
            sender_cpu_s=sender_cpu_ns / 1e9,
            process_cpu_s=_process_cpu_s() - cpu0,
            targets=sum(log.sent for log in self.logs),
            answers=sum(len(log.solutions) for log in self.logs) - answers_before,
            send_lateness_us=lateness.percentiles().as_dict(),
            fifo=fifo,
        )

    def _send_all(self, start_ns: int, slots: int) -> LatencyHistogram:
        """The paced loop: slot j is robot j mod N at start + (j div N) periods + its offset."""
        n, period, offsets = len(self.streams), self.period_ns, self.offsets_ns
        nexts = [s.next for s in self.streams]
        puts = [p.put for p in self._publishers]
        logs, lateness = self.logs, LatencyHistogram()
        sent, skipped = [0] * n, [0] * n
        j, due = 0, start_ns
        while j < slots:
            now = _mono()
            if now < due:
                time.sleep((due - now) / 1e9)
                continue
            lateness.record_ns(now - due)
            while j < slots and due <= now:
                r = j % n
                if now - due < period:
                    puts[r](nexts[r](_mono()))
                    sent[r] += 1
                else:
                    skipped[r] += 1
                j += 1
                due = start_ns + (j // n) * period + offsets[j % n]
        for log, s, k in zip(logs, sent, skipped, strict=True):
            log.sent, log.skipped = s, k
        return lateness

    def close(self) -> list[RobotLog]:
        """Closes the session; returns what each robot was sent and answered."""
        self.session.close()
        return self.logs


def _settled(log: RobotLog) -> bool:
    """True when the robot's newest answer is one it settled on (SETTLED_STATUSES)."""
    try:
        return wire_status(pb.Solution.FromString(log.solutions[-1][1]).status) in SETTLED_STATUSES
    except DecodeError:
        return False


def _fifo(priority: int) -> str:
    """This thread under SCHED_FIFO at ``priority`` (0: back to SCHED_OTHER); what happened."""
    try:
        if priority:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            return f"granted {priority}"
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        return "off"
    except (AttributeError, OSError, ValueError) as exc:
        return f"refused: {type(exc).__name__}: {exc}"


def _stamper(store: list[tuple[int, bytes]]):
    """The receive path of one robot: its answers' arrival time and bytes, nothing else."""
    append = store.append

    def stamp(sample: zenoh.Sample) -> None:
        append((_mono(), sample.payload.to_bytes()))

    return stamp
