"""A pdq-server child process with a client session connected to it, and one robot's handles
on that session: the system tests of pdq-server as a real process (test_server_process,
test_server_lifecycle)."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import zenoh

from pdqik.proto.codec import decode_error_reply, decode_server_status, decode_solution, encode_target
from pdqik.proto.keys import RobotKeys, alive_wildcard
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus

from loopback import connecting_session, drain, endpoint, free_port, wait_for
from server_process import REPO, STARTUP_S

FIFO = zenoh.handlers.FifoChannel
#: A bound on what needs a few ticks and status reports, far beyond any stall of a working machine, s.
PATIENCE_S = 30.0
#: Statuses at which the robot holds the server's answer for the target (not moving there).
SETTLED = (WireStatus.OK, WireStatus.AT_BOUND, WireStatus.UNREACHABLE)


class Server:
    """A pdq-server child process and a client session connected to it."""

    def __init__(self, tmp: Path, robots: list[str], *extra: str, group: bool = False) -> None:
        """``group``: the server leads a process group of its own, so that a test can signal
        it together with its children, as Ctrl-C in a terminal does."""
        self.port = free_port()
        self.log_path = tmp / f"server-{self.port}.log"
        self.stats_path = tmp / f"stats-{self.port}.json"
        args = [
            sys.executable,
            "-m",
            "pdqik.server.runtime.app",
            "--listen",
            endpoint(self.port),
            "--stats-json",
            str(self.stats_path),
            "--log-every-s",
            "1",
            *extra,
        ]
        for name in robots:
            args += ["--robot", str(REPO / "robots" / name)]
        self._log = open(self.log_path, "wb")  # noqa: SIM115 - closed in close()
        self.proc = subprocess.Popen(
            args, stdout=self._log, stderr=subprocess.STDOUT, start_new_session=group
        )
        self.group = group
        self.client = connecting_session(self.port)
        self.alive = self.client.liveliness().declare_subscriber(alive_wildcard(), FIFO(64), history=True)

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")

    def wait_alive(self, count: int) -> set[str]:
        seen: set[str] = set()
        deadline = time.monotonic() + STARTUP_S
        for _ in range(round(STARTUP_S / 0.01) + 1000):  # polls and samples, bounded as the time is
            if len(seen) >= count or time.monotonic() >= deadline or self.proc.poll() is not None:
                break
            sample = self.alive.try_recv()
            if sample is None:
                time.sleep(0.01)
            elif sample.kind == zenoh.SampleKind.PUT:
                seen.add(str(sample.key_expr))
        assert len(seen) == count, f"server not alive:\n{self.log()}"
        return seen

    def close(self) -> None:
        with contextlib.suppress(zenoh.ZError):  # cannot flush to a dead peer; the process is killed anyway
            self.client.close()
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(timeout=10)
        if self.group:  # a viewer logger left behind by a failed test
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, signal.SIGKILL)
        self._log.close()


class Robot:
    """Client-side handles for one robot's keys."""

    def __init__(self, server: Server, robot_id: str) -> None:
        self.id = robot_id
        self.keys = RobotKeys.for_robot(robot_id)
        s = server.client
        self.pub = s.declare_publisher(self.keys.target, congestion_control=zenoh.CongestionControl.BLOCK)
        self.solutions = s.declare_subscriber(self.keys.solution, FIFO(1 << 16))
        self.errors = s.declare_subscriber(self.keys.error, FIFO(1 << 16))
        self.status = s.declare_subscriber(self.keys.status, FIFO(1 << 10))
        self.session = s
        self.settles = 0  # targets sent by settle(), under its own client id
        assert wait_for(lambda: self.pub.matching_status.matching, 10.0)
        time.sleep(0.05)  # let the server learn of our subscribers too

    def send(self, seq: int, pose: Pose) -> None:
        self.pub.put(
            encode_target(self.id, seq, pose, client_send_time_ns=time.monotonic_ns(), client_id="c1")
        )

    def settle(self, pose: Pose, max_ticks: int = 3000):
        """Sends ``pose`` about every millisecond (client "settle", its own sequences) until the
        robot holds the answer (SETTLED): the server moves it there within its motion limits,
        LIMITED or SEARCHING on the way. Returns (that solution, the statuses on the way)."""
        on_the_way = []
        for _ in range(max_ticks):
            self.settles += 1
            self.pub.put(encode_target(self.id, self.settles, pose, time.monotonic_ns(), "settle"))
            sol = self.solution()
            assert sol.client_id == "settle", sol
            if sol.status in SETTLED:
                return sol, on_the_way
            on_the_way.append(WireStatus(sol.status))
            time.sleep(0.001)
        raise AssertionError(f"not settled at {pose} after {max_ticks} ticks: {sol.status} {sol.message}")

    def solution(self, timeout_s: float = 5.0):
        sample = wait_for(self.solutions.try_recv, timeout_s, interval_s=0.0002)
        assert sample is not None, "no solution"
        return decode_solution(sample.payload.to_bytes())

    def error(self, timeout_s: float = 5.0):
        sample = wait_for(self.errors.try_recv, timeout_s)
        assert sample is not None, "no error reply"
        return decode_error_reply(sample.payload.to_bytes())

    def latest_status(self, timeout_s: float = 5.0):
        samples = drain(self.status, timeout_s)
        assert samples, "no status"
        return decode_server_status(samples[-1].payload.to_bytes())

    def query(self, key: str, payload: bytes | None = None):
        replies = self.session.get(key, payload=payload, timeout=10.0)
        reply = wait_for(replies.try_recv, 10.0)
        assert reply is not None, f"no reply on {key}"
        return reply
