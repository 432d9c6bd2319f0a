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

from pdqik.bench.capacity_generator import RobotLog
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
        primed: The priming Targets' sent, answered, superseded, rejected and lost (before the run).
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
    primed: dict[str, int] = field(default_factory=dict)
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
    """The fates of one robot's measured Targets (``epoch_ns``: the streams' client-time epoch),
    and of its priming ones (``primed``: for the comparison with the server's counters)."""
    first, end = log.first_sequence, log.first_sequence + log.sent
    fates = RobotFates(log.robot_id, sent=log.sent, skipped=log.skipped)
    measured, primed = _Fates(range(first, end)), _Fates(range(first - log.primed, first))
    statuses: Counter[int] = Counter()
    for receive_ns, data in log.solutions:
        try:
            sol = pb.Solution.FromString(data)
        except DecodeError:
            fates.undecodable += 1
            continue
        if sol.client_id != log.client_id:
            continue
        if sol.sequence in primed.sequences:
            primed.answer(sol)
        elif sol.sequence not in measured.sequences:
            fates.strays += 1
        elif sol.sequence in measured.answered:
            fates.duplicates += 1
        else:
            measured.answer(sol)
            statuses[sol.status] += 1
            fates.round_trip_us.append((receive_ns - sol.client_send_time_ns - epoch_ns) / 1000.0)
            fates.strays += sum(
                1
                for s in sol.superseded_sequences
                if s not in measured.sequences and s not in primed.sequences
            )
        for other in (measured, primed):  # a priming target may be superseded by the first measured one
            other.superseded.update(s for s in sol.superseded_sequences if s in other.sequences)
    _reject(log, fates, measured, primed)
    fates.answered, fates.superseded, fates.rejected, fates.lost = measured.counts()
    fates.primed = dict(zip(("answered", "superseded", "rejected", "lost"), primed.counts(), strict=True))
    fates.primed["sent"] = log.primed
    fates.missed = sum(statuses[s] for s in _MISSED)
    fates.expired = statuses[int(WireStatus.EXPIRED)]
    fates.statuses = {_name(s): n for s, n in sorted(statuses.items())}
    return fates


class _Fates:
    """The sequences of a range answered, superseded and rejected."""

    def __init__(self, sequences: range) -> None:
        self.sequences = sequences
        self.answered: set[int] = set()
        self.superseded: set[int] = set()
        self.rejected: set[int] = set()

    def answer(self, sol: pb.Solution) -> None:
        self.answered.add(sol.sequence)

    def counts(self) -> tuple[int, int, int, int]:
        """(answered, superseded and not answered, rejected and neither, lost: the rest)."""
        superseded = self.superseded - self.answered
        rejected = self.rejected - self.answered - superseded
        lost = len(self.sequences) - len(self.answered | superseded | rejected)
        return len(self.answered), len(superseded), len(rejected), lost


def _name(status: int) -> str:
    try:
        return WireStatus(status).name
    except ValueError:  # a newer server's status
        return str(status)


def _reject(log: RobotLog, fates: RobotFates, measured: _Fates, primed: _Fates) -> None:
    for data in log.errors:
        try:
            err = pb.ErrorReply.FromString(data)
        except DecodeError:
            fates.undecodable += 1
            continue
        if err.client_id != log.client_id or not err.HasField("sequence"):
            continue
        for fates_of in (measured, primed):
            if err.sequence in fates_of.sequences:
                fates_of.rejected.add(err.sequence)
                break
        else:
            fates.strays += 1


@dataclass(frozen=True, slots=True)
class StepTotals:
    """Every robot's fates and answers by status added up, the pooled round trip and the worst
    robot's p99."""

    targets: dict
    statuses: dict[str, int]
    round_trip_us: dict
    worst_robot_p99_us: float | None
    closes: bool

    def as_dict(self) -> dict:
        """Its figures."""
        return {
            "targets": self.targets,
            "statuses": self.statuses,
            "round_trip_us": self.round_trip_us,
            "worst_robot_p99_us": self.worst_robot_p99_us,
            "closes": self.closes,
        }


COUNTS = ("sent", "answered", "superseded", "rejected", "lost", "missed", "expired", "skipped")


def totals(robots: list[RobotFates]) -> StepTotals:
    """The step's totals."""
    pooled = np.concatenate([np.asarray(r.round_trip_us, dtype=float) for r in robots] or [np.zeros(0)])
    p99s = [percentiles(r.round_trip_us)["p99"] for r in robots if r.round_trip_us]
    statuses: Counter[str] = Counter()
    for r in robots:
        statuses.update(r.statuses)
    return StepTotals(
        targets={k: sum(getattr(r, k) for r in robots) for k in COUNTS},
        statuses=dict(sorted(statuses.items())),
        round_trip_us=percentiles(pooled),
        worst_robot_p99_us=max(p99s) if p99s else None,
        closes=all(r.closes for r in robots),
    )


def server_agreement(fates: RobotFates, counters: dict) -> dict:
    """The server's counters of one robot beside the generator's, and whether they agree.

    With nothing lost (priming Targets included), the server's received, answered and superseded
    are exactly the generator's, its priming Targets included; a loss makes them bounds only.
    """
    p = fates.primed
    ours = {
        "received": fates.sent - fates.lost + p["sent"] - p["lost"],
        "answered": fates.answered + p["answered"],
        "superseded": fates.superseded + p["superseded"],
    }
    theirs: dict[str, int | None] = {k: counters.get(k) for k in ours}
    if fates.lost == 0 and p["lost"] == 0:
        agrees = ours == theirs
    else:  # lost on the way in (not received) or on the way out (answered, never seen)
        agrees = all((n := theirs[k]) is not None and n >= ours[k] for k in ours)
    return {"generator": ours, "server": theirs, "agrees": agrees}
