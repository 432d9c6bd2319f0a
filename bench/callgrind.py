"""`pdq-bench callgrind`: instructions per streamed answer, counted by valgrind's callgrind.

The server's parts (callgrind_server.py: session, RobotService per robot, the unknown-robot
watcher, the loop, warm-up and frozen heap, as pdq-server builds them) run under
``valgrind --tool=callgrind``; this process is their client, outside valgrind, in closed loop:
each round sends one target of the paper's circle (radius 12 % of L at 90 % height, 0.01 mm steps)
to every robot and waits for every Solution before the next. Every thread of the server
process is counted (Zenoh's receive and transmit threads as much as the loop's), from the
first mark to the last, so the figure is the whole streamed answer: receive, decode, Tracker,
encode, put. Instruction counts do not depend on the machine's load; they do on the build of
Python, Zenoh and the compiler.

Printed (and with ``--json PATH`` written) per phase: instructions per answer in all and in the
loop's thread, and per idle tick.
"""

from __future__ import annotations

import argparse
import json
import logging
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import zenoh

from pdqik.bench.callgrind_server import CIRCLE_STEP_MM, READY_LINE, robots_of
from pdqik.bench.errors import BenchError, BenchOptionsError
from pdqik.common.processes import free_loopback_port, stop_child
from pdqik.common.progress import Progress
from pdqik.common.target_paths import circle
from pdqik.proto import encoding
from pdqik.proto.codec import decode_solution, encode_target
from pdqik.proto.keys import RobotKeys
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.proto.transport import TransportOptions, open_from_options

_log = logging.getLogger("pdqik.bench")
DEFAULT_ROBOT = Path(__file__).resolve().parents[1] / "robots" / "paper3.toml"
CLIENT_ID = "callgrind"
#: A round's answers must all come back within this, s (valgrind runs the server slowly).
ROUND_TIMEOUT_S = 60.0
STARTUP_TIMEOUT_S = 600.0
#: Rounds all robots answer OK on the circle before counting starts.
SETTLED_ROUNDS = 20
_TRIGGER = re.compile(r"^desc: Trigger: dump (?P<name>\S+)", re.MULTILINE)
_TOTALS = re.compile(r"^summary: (?P<ir>\d+)", re.MULTILINE)
_THREAD = re.compile(r"-(?P<thread>\d+)$")


@dataclass(frozen=True, slots=True)
class Phase:
    """One measured phase.

    Attributes:
        name: rounds_with_ticks, rounds or ticks.
        units: Answers (rounds x robots) or ticks counted in it.
        instructions: Every thread's instructions.
        loop_instructions: The loop thread's (the process's main thread).
    """

    name: str
    units: int
    instructions: int
    loop_instructions: int

    @property
    def per_unit(self) -> float:
        """Instructions per answer (per tick for ``ticks``)."""
        return self.instructions / self.units

    @property
    def loop_per_unit(self) -> float:
        """The loop thread's share per answer (per tick)."""
        return self.loop_instructions / self.units


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Flags of `pdq-bench callgrind`."""
    p.add_argument("--robot", type=Path, default=DEFAULT_ROBOT, metavar="FILE", help="robot file (paper3)")
    p.add_argument("--robots", type=int, default=1, help="robots of that geometry served by one process")
    p.add_argument("--rounds", type=int, default=500, help="rounds per measured phase (one target per robot)")
    p.add_argument(
        "--warmup-rounds", type=int, default=200, help="rounds before counting starts (the approach)"
    )
    p.add_argument("--ticks", type=int, default=500, help="idle ticks counted")
    p.add_argument("--json", type=Path, metavar="PATH", help="also write the figures as JSON to PATH")
    p.add_argument("--keep", type=Path, metavar="DIR", help="keep callgrind's files in DIR")


def _check(args: argparse.Namespace) -> None:
    for name, low, high in (("robots", 1, 64), ("rounds", 10, 1_000_000), ("warmup_rounds", 50, 1_000_000)):
        v = getattr(args, name)
        if not low <= v <= high:
            raise BenchOptionsError(f"--{name.replace('_', '-')} {v}: allowed {low}..{high}")
    if not 1 <= args.ticks <= 1_000_000:
        raise BenchOptionsError(f"--ticks {args.ticks}: allowed 1..1000000")
    if shutil.which("valgrind") is None:
        raise BenchError("valgrind is not installed (Debian: apt-get install valgrind)")


def _command(args: argparse.Namespace, endpoint: str, out: Path) -> list[str]:
    return [
        "valgrind",
        "--tool=callgrind",
        "--instr-atstart=no",
        "--separate-threads=yes",
        f"--callgrind-out-file={out}/callgrind.out",
        sys.executable,
        "-m",
        "pdqik.bench.callgrind_server",
        "--robot",
        str(args.robot),
        "--robots",
        str(args.robots),
        "--listen",
        endpoint,
        "--warmup-rounds",
        str(args.warmup_rounds),
        "--rounds",
        str(args.rounds),
        "--ticks",
        str(args.ticks),
    ]


class _Client:
    """One session steering every robot, closed loop: a round's targets, then its answers."""

    def __init__(self, endpoint: str, robot_ids: list[str], length_mm: float) -> None:
        self.session = open_from_options(TransportOptions(role="client", connect=(endpoint,)))
        keys = [RobotKeys.for_robot(r) for r in robot_ids]
        self._robot_ids = robot_ids
        self._pubs = [
            self.session.declare_publisher(
                k.target,
                express=True,
                congestion_control=zenoh.CongestionControl.BLOCK,
                encoding=encoding.TARGET,
            )
            for k in keys
        ]
        self._subs = [
            self.session.declare_subscriber(k.solution, zenoh.handlers.FifoChannel(64)) for k in keys
        ]
        self._alive = [self.session.liveliness().declare_subscriber(k.alive, history=True) for k in keys]
        self._poses = circle(length_mm, CIRCLE_STEP_MM).poses()
        self.sequence = self._at = 0  # the last sequence sent; where on the circle
        self.statuses: dict[str, int] = {}

    def wait_alive(self, proc: subprocess.Popen, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        for sub in self._alive:
            while sub.try_recv() is None:
                if proc.poll() is not None or time.monotonic() > deadline:
                    raise BenchError("the measured server did not declare its robots alive")
                time.sleep(0.05)

    def round(self, count_status: bool, settling: bool) -> bool:
        """Sends one target to every robot and waits for their Solutions; True when all are OK.
        While ``settling`` the circle's start is sent until they are (the approach)."""
        self.sequence += 1
        p = self._poses[self._at % len(self._poses)]
        pose = Pose(tuple(p[:3]), tuple(p[3:]))
        for robot_id, pub in zip(self._robot_ids, self._pubs, strict=True):
            pub.put(encode_target(robot_id, self.sequence, pose, time.monotonic_ns(), CLIENT_ID))
        deadline = time.monotonic() + ROUND_TIMEOUT_S
        ok = True
        for sub in self._subs:
            sample = sub.try_recv()
            while sample is None:
                if time.monotonic() > deadline:
                    raise BenchError(f"no answer to round {self.sequence} within {ROUND_TIMEOUT_S:g} s")
                time.sleep(0.0002)
                sample = sub.try_recv()
            status = WireStatus(decode_solution(sample.payload.to_bytes()).status)
            ok = ok and status == WireStatus.OK
            if count_status:
                self.statuses[status.name] = self.statuses.get(status.name, 0) + 1
        if ok or not settling:
            self._at += 1
        return ok


def _stream(client: _Client, args: argparse.Namespace) -> None:
    """Every round of the run: the warm-up (settled on the circle before it ends), the phases."""
    total = args.warmup_rounds + 2 * args.rounds
    settled_at = None
    with Progress(total, "pdq-bench callgrind", unit="round") as bar:
        for k in range(total):
            ok = client.round(count_status=k >= args.warmup_rounds, settling=settled_at is None)
            if ok and settled_at is None:
                settled_at = k
            bar.advance(1)
            if k + 1 == args.warmup_rounds and (settled_at is None or k - settled_at < SETTLED_ROUNDS):
                raise BenchError(
                    f"the robots had not settled on the circle after {args.warmup_rounds} warm-up "
                    f"rounds (the approach still moving at its motion limits); raise --warmup-rounds"
                )


def _read_phases(folder: Path, answers: int, ticks: int) -> list[Phase]:
    """Sums callgrind's files per dump (one per thread); thread 1 is the loop's."""
    totals: dict[str, list[int]] = {}
    for path in sorted(folder.glob("callgrind.out*")):
        text = path.read_text(encoding="utf-8", errors="replace")
        trigger, total = _TRIGGER.search(text), _TOTALS.search(text)
        if trigger is None or total is None:
            continue  # the dump at exit
        thread = _THREAD.search(path.name)
        entry = totals.setdefault(trigger["name"], [0, 0])
        entry[0] += int(total["ir"])
        if thread is not None and int(thread["thread"]) == 1:
            entry[1] += int(total["ir"])
    units = {"rounds_with_ticks": answers, "rounds": answers, "ticks": ticks}
    missing = sorted(set(units) - set(totals))
    if missing:
        raise BenchError(f"callgrind wrote no counts for {missing} in {folder}")
    return [Phase(name, n, *totals[name]) for name, n in units.items()]


def _measure(args: argparse.Namespace, folder: Path) -> tuple[list[Phase], dict[str, int]]:
    endpoint = f"tcp/127.0.0.1:{free_loopback_port()}"
    robots = robots_of(args.robot, args.robots)
    log = open(folder / "server.log", "wb")  # noqa: SIM115 - closed below
    proc = subprocess.Popen(_command(args, endpoint, folder), stdout=subprocess.PIPE, stderr=log)
    try:
        client = _Client(endpoint, [r.robot_id for r in robots], robots[0].total_length_mm)
        try:
            client.wait_alive(proc, STARTUP_TIMEOUT_S)
            assert proc.stdout is not None  # piped above
            if proc.stdout.readline().decode().strip() != READY_LINE:
                raise BenchError(f"the measured server did not start; see {folder / 'server.log'}")
            _stream(client, args)
        finally:
            client.session.close()
        out, _ = proc.communicate(timeout=STARTUP_TIMEOUT_S)
        if proc.returncode != 0:
            raise BenchError(f"the measured server exited {proc.returncode}; see {folder / 'server.log'}")
        _log.debug("server: %s", out.decode().strip())
    finally:
        stop_child(proc)
        log.close()
    if set(client.statuses) != {"OK"}:
        raise BenchError(
            f"the measured answers were not all OK ({client.statuses}): the figure would mix in slow paths"
        )
    return _read_phases(folder, args.rounds * args.robots, args.ticks), client.statuses


def run(args: argparse.Namespace) -> int:
    """Runs the measurement and prints the figures; returns the exit code."""
    _check(args)
    with tempfile.TemporaryDirectory(prefix="pdq-callgrind-") as tmp:
        folder = Path(tmp)
        try:
            phases, statuses = _measure(args, folder)
        finally:
            if args.keep is not None:
                shutil.copytree(folder, args.keep, dirs_exist_ok=True)
    print(f"robot {args.robot.stem} x {args.robots}, {args.rounds} rounds per phase, statuses {statuses}")
    print(f"{'phase':<20}{'units':>8}{'instr/unit':>14}{'loop thread':>14}")
    for ph in phases:
        print(f"{ph.name:<20}{ph.units:>8}{ph.per_unit:>14.0f}{ph.loop_per_unit:>14.0f}")
    if args.json is not None:
        record = {
            "robot": str(args.robot),
            "robots": args.robots,
            "rounds": args.rounds,
            "warmup_rounds": args.warmup_rounds,
            "statuses": statuses,
            "phases": [
                {**asdict(p), "per_unit": p.per_unit, "loop_per_unit": p.loop_per_unit} for p in phases
            ],
        }
        args.json.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    return 0
