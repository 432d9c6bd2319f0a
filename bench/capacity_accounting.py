"""The fate of every Target of a capacity run, per robot, decoded after the run.

Per robot: sent = answered + superseded + rejected + lost, where answered are the sequences
with a Solution of the robot's client, superseded the ones a later Solution lists (and none
answered), rejected the ones an ErrorReply names, and lost the rest; misses are the answers
flagged DEADLINE_MISSED or EXPIRED. The accounting closes when every answered, superseded or
rejected sequence is one that was sent and each was answered at most once. The server's own
counters (its --stats-json) are set beside it: with nothing lost, the server received, answered
and superseded exactly what the generator counts (its priming Targets included).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from google.protobuf.message import DecodeError

from pdqik.bench.capacity_generator import PRIME_TARGETS, RobotLog
from pdqik.bench.capacity_targets import SEQUENCE_BASE
from pdqik.bench.figures import percentiles
from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.status import WireStatus

_MISSED = (int(WireStatus.DEADLINE_MISSED), int(WireStatus.EXPIRED))


@dataclass
class RobotFates:
    """One robot's accounting over a run.

    Attributes:
        robot_id: The robot.
        sent, answered, superseded, rejected, lost: Targets by fate (sent is their sum).
        missed: Answers flagged DEADLINE_MISSED or EXPIRED (in answered).
        expired: Answers flagged EXPIRED (in missed).
        skipped: Slots the generator did not send (it was more than a period late).
        duplicates: Sequences answered more than once (0 unless something is wrong).
        strays: Answers, supersedings or rejections of sequences never sent (0 likewise).
        undecodable: Replies that did not decode (0 likewise).
        statuses: Answers by their status name.
        round_trip_us: Send to receipt of each answer, us (pooled by the caller).
    """

    robot_id: str
    sent: int = 0
    answered: int = 0
    superseded: int = 0
    rejected: int = 0
    lost: int = 0
    missed: int = 0
    expired: int = 0
    skipped: int = 0
    duplicates: int = 0
    strays: int = 0
    undecodable: int = 0
    statuses: dict[str, int] = field(default_factory=dict)
    round_trip_us: list[float] = field(default_factory=list)

    @property
    def closes(self) -> bool:
        """True when every fate is of a sequence sent, counted once, and they add up."""
        total = self.answered + self.superseded + self.rejected + self.lost
        return total == self.sent and self.lost >= 0 and not (self.duplicates or self.strays)

    def as_dict(self) -> dict:
        """The counts (no samples), the round trip's percentiles and whether it closes."""
        out = {k: v for k, v in self.__dict__.items() if k != "round_trip_us"}
        return {**out, "round_trip_us": percentiles(self.round_trip_us), "closes": self.closes}


def account(log: RobotLog, epoch_ns: int) -> RobotFates:
    """The fates of one robot's measured Targets (``epoch_ns``: the streams' client-time epoch)."""
    first, end = log.first_sequence, log.first_sequence + log.sent
    fates = RobotFates(log.robot_id, sent=log.sent, skipped=log.skipped)
    answered: set[int] = set()
    superseded: set[int] = set()
    statuses: Counter[int] = Counter()
    primed = range(SEQUENCE_BASE, first)
    for receive_ns, data in log.solutions:
        try:
            sol = pb.Solution.FromString(data)
        except DecodeError:
            fates.undecodable += 1
            continue
        if sol.client_id != log.client_id or sol.sequence in primed:
            continue
        if not first <= sol.sequence < end:
            fates.strays += 1
            continue
        if sol.sequence in answered:
            fates.duplicates += 1
            continue
        answered.add(sol.sequence)
        statuses[sol.status] += 1
        fates.round_trip_us.append((receive_ns - sol.client_send_time_ns - epoch_ns) / 1000.0)
        for s in sol.superseded_sequences:
            if first <= s < end:
                superseded.add(s)
            elif s not in primed:
                fates.strays += 1
    rejected = _rejected(log, fates, primed, first, end)
    fates.answered = len(answered)
    fates.superseded = len(superseded - answered)
    fates.rejected = len(rejected - answered - superseded)
    fates.lost = log.sent - len(answered | superseded | rejected)
    fates.missed = sum(statuses[s] for s in _MISSED)
    fates.expired = statuses[int(WireStatus.EXPIRED)]
    fates.statuses = {_name(s): n for s, n in sorted(statuses.items())}
    return fates


def _name(status: int) -> str:
    try:
        return WireStatus(status).name
    except ValueError:  # a newer server's status
        return str(status)


def _rejected(log: RobotLog, fates: RobotFates, primed: range, first: int, end: int) -> set[int]:
    rejected: set[int] = set()
    for data in log.errors:
        try:
            err = pb.ErrorReply.FromString(data)
        except DecodeError:
            fates.undecodable += 1
            continue
        if err.client_id != log.client_id or not err.HasField("sequence") or err.sequence in primed:
            continue
        if first <= err.sequence < end:
            rejected.add(err.sequence)
        else:
            fates.strays += 1
    return rejected


@dataclass(frozen=True, slots=True)
class StepTotals:
    """Every robot's fates added up, the pooled round trip and the worst robot's p99."""

    targets: dict
    round_trip_us: dict
    worst_robot_p99_us: float | None
    closes: bool

    def as_dict(self) -> dict:
        """Its figures."""
        return {
            "targets": self.targets,
            "round_trip_us": self.round_trip_us,
            "worst_robot_p99_us": self.worst_robot_p99_us,
            "closes": self.closes,
        }


COUNTS = ("sent", "answered", "superseded", "rejected", "lost", "missed", "expired", "skipped")


def totals(robots: list[RobotFates]) -> StepTotals:
    """The step's totals."""
    pooled = np.concatenate([np.asarray(r.round_trip_us, dtype=float) for r in robots] or [np.zeros(0)])
    p99s = [percentiles(r.round_trip_us)["p99"] for r in robots if r.round_trip_us]
    return StepTotals(
        targets={k: sum(getattr(r, k) for r in robots) for k in COUNTS},
        round_trip_us=percentiles(pooled),
        worst_robot_p99_us=max(p99s) if p99s else None,
        closes=all(r.closes for r in robots),
    )


def server_agreement(fates: RobotFates, counters: dict) -> dict:
    """The server's counters of one robot beside the generator's, and whether they agree.

    With nothing lost, the server's received, answered and superseded are the generator's plus
    its PRIME_TARGETS answered priming Targets; a loss makes the server's counts a bound only.
    """
    ours = {
        "received": fates.sent - fates.lost + PRIME_TARGETS,
        "answered": fates.answered + PRIME_TARGETS,
        "superseded": fates.superseded,
    }
    theirs: dict[str, int | None] = {k: counters.get(k) for k in ours}
    if fates.lost == 0:
        agrees = ours == theirs
    else:  # lost on the way in (not received) or on the way out (answered, never seen)
        agrees = all((n := theirs[k]) is not None and n >= ours[k] for k in ours)
    return {"generator": ours, "server": theirs, "agrees": agrees}
