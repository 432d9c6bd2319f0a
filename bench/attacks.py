"""The attacks of `pdq-bench attack`, each run from an attacker session of its own.

* ``stop``: SIGSTOP the server for --stop-s (2 s), then SIGCONT;
* ``payload``: a Target of one valid field repeated for 16 MB with its last byte cut off (the
  server's Zenoh drops it: over its 64 KiB message cap), then the same at 60 KB (under Zenoh's
  cap, over the server's 1 KiB payload cap: answered TOO_LARGE);
* ``strings``: Targets with a 1 MB robot_id (dropped by Zenoh), a 900-character robot_id and a
  900-character client_id (answered TOO_LARGE, echoed cut to 64 characters);
* ``queries``: --queries (2000) concurrent solve queries, each with a valid Target;
* ``two-clients``: no attacker: a second victim with pdq-haptic's defaults on the same robot;
* ``none``: no attack: the victim alone for --stuck-s, the baseline of the stuck peer's figures
  (the same machine, the same duration; the CPU each process used is a detail, as there);
* ``stuck-peer``: a peer (a process of its own, stuck_peer.py) sends --stuck-rate (500) info
  queries per second through a link that stops reading towards it once its first reply came, for
  --stuck-s (6 s); its counts and the link's are the attack's details;
* ``reading-peer``: the same peer and queries through a link that keeps reading: the control of
  ``stuck-peer`` (what the queries cost the machine, without anybody being stuck);

A kind is a method ``_<kind>`` of Attacker that returns its description; it may set
``self.window`` (the attack's own start and end, monotonic ns) and ``self.details``.

The attacker's replies (error replies on the robot's error key, query replies) are counted by
status; a query that ended without any reply counts as "no reply".
"""

from __future__ import annotations

import argparse
import collections
import os
import signal
import struct
import tempfile
import time
from pathlib import Path

import zenoh

from pdqik.bench.proc_stats import MachineCpu, cpu_seconds, machine_cpu
from pdqik.bench.stuck_peer import StuckPeer
from pdqik.common.polling import wait_for
from pdqik.proto import pdqik_pb2 as pb
from pdqik.proto.codec import decode_error_reply, encode_target
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus

ATTACKS = ("none", "stop", "payload", "strings", "queries", "two-clients", "stuck-peer", "reading-peer")
#: The kinds that provoke no replies of their own to count.
_NO_REPLIES = ("none", "two-clients", "stop", "stuck-peer", "reading-peer")
#: How long the attacker listens for its replies after the attack, s.
REPLY_WAIT_S = 1.5
#: The error replies an attack provokes (the over-long or oversized Targets the server takes in and
#: answers TOO_LARGE): the attacker listens until they are all in, up to REPLY_TIMEOUT_S.
_EXPECTED_REPLIES = {"payload": 1, "strings": 2}
#: The longest the attacker waits for those replies (or for its publisher to reach the server), s:
#: a machine pinned to one core answers in seconds what a quiet one answers in milliseconds.
REPLY_TIMEOUT_S = 30.0
#: How often it looks, s.
_POLL_S = 0.01


def crafted_payload(size: int) -> bytes:
    """``size`` bytes of one valid Target field (x_mm, a double) repeated, the last byte cut off."""
    field = b"\x29" + struct.pack("<d", 1.0)
    return (field * (size // len(field) + 1))[: size - 1]


def _status_name(value: int) -> str:
    try:
        return WireStatus(value).name
    except ValueError:
        return f"unknown {value}"


class Attacker:
    """A session of its own on the served robot, counting the replies it provokes.

    Args:
        served: The server.
        args: The command line (stop_s, queries, stuck_s, stuck_rate, via_router).

    Attributes:
        window: The last attack's (start, end), monotonic ns.
        details: What the last attack adds to its figures (e.g. the stuck peer's counts).
    """

    def __init__(self, served, args: argparse.Namespace) -> None:
        self.served, self.args = served, args
        self.session = served.session()
        served.wait_alive(self.session)
        keys = served.keys
        self._errors = self.session.declare_subscriber(keys.error, zenoh.handlers.FifoChannel(1 << 16))
        self._target = self.session.declare_publisher(keys.target)
        # the server hears it
        wait_for(lambda: self._target.matching_status.matching, REPLY_TIMEOUT_S, _POLL_S)
        self.replies: collections.Counter[str] = collections.Counter()
        self.window: tuple[int, int] | None = None
        self.details: dict = {}

    def close(self) -> None:
        """Closes the attacker's session."""
        self.session.close()

    def run(self, kind: str) -> dict:
        """Runs one attack; returns its window (monotonic ns), description, the replies and its
        details."""
        self.window, self.details = None, {}
        start = time.monotonic_ns()
        description = getattr(self, "_" + kind.replace("-", "_"))()
        start, end = self.window or (start, time.monotonic_ns())
        expected = _EXPECTED_REPLIES.get(kind)
        if expected is not None:
            wait_for(lambda: self._count_errors() >= expected, REPLY_TIMEOUT_S, _POLL_S)
        elif kind not in _NO_REPLIES:
            time.sleep(REPLY_WAIT_S)
            self._count_errors()
        return {
            "start_ns": start,
            "end_ns": end,
            "description": description,
            "replies": dict(self.replies),
            "details": self.details,
        }

    def _count_errors(self) -> int:
        """Counts the error replies received so far; returns how many the attacker has counted."""
        sample = self._errors.try_recv()
        while sample is not None:
            err = decode_error_reply(sample.payload.to_bytes())
            if err.client_id in ("", "attacker"):  # not the victims' own
                self.replies[f"error {_status_name(err.status)} ({len(err.message)}-char message)"] += 1
            sample = self._errors.try_recv()
        return sum(n for key, n in self.replies.items() if key.startswith("error "))

    def _stop(self) -> str:
        pid = self.served.proc.pid
        os.kill(pid, signal.SIGSTOP)
        try:
            time.sleep(self.args.stop_s)
        finally:
            os.kill(pid, signal.SIGCONT)
        return f"SIGSTOP of the server (pid {pid}) for {self.args.stop_s:g} s, then SIGCONT"

    def _payload(self) -> str:
        self._target.put(crafted_payload(16 << 20))
        time.sleep(0.5)
        self._target.put(crafted_payload(60_000))
        return "a 16 MB crafted Target (one field repeated, last byte cut), then the same at 60 KB"

    def _strings(self) -> str:
        pose = Pose((0.0, 0.0, 150.0))
        big = pb.Target(
            protocol_version=2, robot_id="r" * (1 << 20), sequence=1, qw=1.0, client_id="attacker"
        )
        self._target.put(big.SerializeToString())
        long_robot = pb.Target(
            protocol_version=2, robot_id="r" * 900, sequence=2, qw=1.0, client_id="attacker"
        )
        self._target.put(long_robot.SerializeToString())
        payload = bytearray(
            encode_target(self.served.keys.robot_id, 3, pose, time.monotonic_ns(), "attacker")
        )
        long_client = pb.Target.FromString(bytes(payload))
        long_client.client_id = "c" * 900
        self._target.put(long_client.SerializeToString())
        return "Targets with a 1 MB robot_id, a 900-character robot_id and a 900-character client_id"

    def _queries(self) -> str:
        count = self.args.queries
        pose = Pose((10.0, 0.0, 150.0))
        robot_id = self.served.keys.robot_id
        handlers = []
        for i in range(count):
            payload = encode_target(robot_id, i + 1, pose, time.monotonic_ns(), "attacker")
            handlers.append(
                self.session.get(
                    self.served.keys.solve, payload=payload, handler=zenoh.handlers.FifoChannel(4)
                )
            )
        deadline = time.monotonic() + 10.0
        for h in handlers:
            reply = None
            while reply is None and time.monotonic() < deadline:
                try:
                    reply = h.recv()  # ends with an error once the query is finished without a reply
                except zenoh.ZError:
                    break
            if reply is None:
                self.replies["no reply"] += 1
            elif reply.ok is not None:
                self.replies["solution"] += 1
            else:
                err = decode_error_reply(reply.err.payload.to_bytes())
                self.replies[f"reply_err {_status_name(err.status)}"] += 1
        return f"{count} concurrent solve queries"

    def _none(self) -> str:
        self._hold(self.args.stuck_s)
        return f"no attack: the victim alone for {self.args.stuck_s:g} s"

    def _hold(self, seconds: float, **others: int) -> None:
        """Waits ``seconds`` as the attack's window, measuring the CPU that the server, this
        process (and its links) and ``others`` (name: pid) used meanwhile (details["cpu"])."""
        pids = {"server": self.served.proc.pid, "bench": os.getpid(), **others}
        before = ({k: cpu_seconds(pid) for k, pid in pids.items()}, machine_cpu())
        start = time.monotonic_ns()
        time.sleep(seconds)
        self.window = (start, time.monotonic_ns())
        self.details["cpu"] = _cpu_shares(pids, before, self.window)

    def _two_clients(self) -> str:
        return "two pdq-haptic clients with the defaults on one robot (no attacker)"

    def _stuck_peer(self) -> str:
        return self._querying_peer(stuck=True)

    def _reading_peer(self) -> str:
        return self._querying_peer(stuck=False)

    def _querying_peer(self, stuck: bool) -> str:
        """The stuck peer, or (stuck=False) the same peer whose link keeps reading: the control
        that tells what its queries cost the machine from what its being stuck costs."""
        mode = "client" if self.args.via_router else "peer"
        rate = self.args.stuck_rate
        with (
            tempfile.TemporaryDirectory(prefix="pdq-stuck-") as tmp,
            StuckPeer(self.served.endpoint, Path(tmp), mode, self.served.keys.robot_id, rate) as peer,
        ):
            if stuck:
                peer.get_stuck()
            else:
                peer.wait_ready()
            self._hold(self.args.stuck_s, stuck_peer=peer.proc.pid)
            self.details["stuck_peer"] = peer.stop()
        where = "through pdq-router, in client mode" if self.args.via_router else "in peer mode"
        what = "that stopped reading its socket" if stuck else "that reads its replies (the control)"
        return f"a peer {where} sending {rate:g} info queries/s {what} for {self.args.stuck_s:g} s"


def _cpu_shares(
    pids: dict[str, int], before: tuple[dict[str, float], MachineCpu], window: tuple[int, int]
) -> dict:
    """The CPU each process used over the window, in CPUs (1.0 = one CPU all along), and the
    machine's busy and stolen share of all its CPUs: whether the machine itself was saturated
    (the stuck peer, the bench's link and the victim share it with the server here)."""
    used, machine = before
    elapsed_s = (window[1] - window[0]) / 1e9
    shares = {f"{k}_cpus": (cpu_seconds(pid) - used[k]) / elapsed_s for k, pid in pids.items()}
    spent = machine_cpu().minus(machine)
    total = spent.busy_s + spent.idle_s + spent.steal_s
    shares["machine_busy_share"] = spent.busy_s / total if total > 0 else 0.0
    shares["machine_steal_share"] = spent.steal_s / total if total > 0 else 0.0
    shares["cpus"] = len(os.sched_getaffinity(0))
    return shares
