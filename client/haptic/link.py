"""The loop's link to the robot: targets out, answers in, each answer paired with when its
target was produced (on the loop's clock), so that its age is measured on one clock.

* DirectLink sends at once and takes the client's newest answer.
* DelayLine holds every target ``delay/2`` before it is sent and every answer ``delay/2``
  after it arrived (order kept), on the loop's clock: an injected round-trip delay inside the
  client process, for tests and ``pdq-bench teleop``. It can also hold all answers back for a
  while (``stall``), as a stalled link or server would. With ``lockstep`` (simulated time) it
  first waits, in real time, for the server's answer to the last target it sent, so that the
  round trip in the loop's ticks is exactly the injected delay on any machine.
"""

from __future__ import annotations

import time
from collections import deque

from pdqik.client.connection import RobotClient
from pdqik.client.haptic.checks import check_range
from pdqik.client.solution import Solution
from pdqik.proto.pose import Pose

#: Targets whose production time is kept (an answer to an older one is treated as stale).
PRODUCED_RING = 4096
#: How long a lockstep DelayLine waits for the answer to its last target, s (then it goes on: that
#: tick sees no newer answer, as on a stalled link).
LOCKSTEP_WAIT_S = 5.0
#: How often a lockstep DelayLine looks for that answer, s.
LOCKSTEP_POLL_S = 50e-6


class DirectLink:
    """Targets out and answers in without delay.

    Args:
        client: The robot's client.
    """

    def __init__(self, client: RobotClient) -> None:
        self.client = client
        self._produced: list[tuple[int, int, Pose] | None] = [None] * PRODUCED_RING

    @property
    def server_present(self) -> bool:
        """True while the server holds the robot's token."""
        return self.client.server_present

    def _put(self, pose: Pose, produced_ns: int) -> None:
        sequence = self.client.send_target(pose)
        self._produced[sequence % PRODUCED_RING] = (sequence, produced_ns, pose)

    def send(self, pose: Pose, now_ns: int) -> None:
        """Sends one target produced at now_ns."""
        self._put(pose, now_ns)

    def target_of(self, answer: Solution) -> tuple[int, Pose] | None:
        """(when the answer's target was produced, ns; its pose), or None when not known."""
        entry = self._produced[answer.sequence % PRODUCED_RING]
        if entry is None or entry[0] != answer.sequence:
            return None
        return entry[1], entry[2]

    def newest(self, now_ns: int) -> Solution | None:
        """The newest answer delivered by now_ns, or None."""
        return self.client.latest_solution()


class DelayLine(DirectLink):
    """Targets and answers each held back by half the round-trip delay.

    Args:
        client: The robot's client.
        delay_ms: The injected round trip, ms (half each way).
        lockstep: Before each answer is taken in, wait (at most LOCKSTEP_WAIT_S of real time) for
            the server's answer to the last target sent: for a loop on simulated time, whose
            ticks must not depend on how fast the machine answers.
    """

    def __init__(self, client: RobotClient, delay_ms: float, lockstep: bool = False) -> None:
        super().__init__(client)
        self.lockstep = lockstep
        self._awaited = 0
        self.half_ns = round(check_range("delay_ms", delay_ms, 0.0, 10_000.0, "ms") * 5e5)
        self._out: deque[tuple[int, Pose, int]] = deque()
        self._in: deque[tuple[int, Solution]] = deque()
        self._seen: Solution | None = None
        self._delivered: Solution | None = None
        self._stall: tuple[float, float] | None = None
        self._stall_ns = (-1, -1)
        self._origin_ns: int | None = None

    def send(self, pose: Pose, now_ns: int) -> None:
        if self._origin_ns is None:
            self._origin_ns = now_ns
            if self._stall is not None:
                begin, length = self._stall
                self._stall_ns = (now_ns + round(begin * 1e9), now_ns + round((begin + length) * 1e9))
        self._out.append((now_ns + self.half_ns, pose, now_ns))
        while self._out and self._out[0][0] <= now_ns:
            _, held, produced = self._out.popleft()
            self._put(held, produced)
            self._awaited = self.client.last_sequence

    def stall(self, begin_s: float, length_s: float) -> None:
        """Holds every answer back for ``length_s`` from ``begin_s`` after the first send: a
        stalled link (or server); then the newest answer comes through at once."""
        self._stall = (
            check_range("stall begin_s", begin_s, 0.0, 1e6, "s"),
            check_range("stall length_s", length_s, 0.0, 1e6, "s"),
        )

    def newest(self, now_ns: int) -> Solution | None:
        if self.lockstep:
            self._await_answer()
        latest = self.client.latest_solution()
        if latest is not None and latest is not self._seen:
            self._seen = latest
            self._in.append((now_ns + self.half_ns, latest))
        begin, end = self._stall_ns
        if not begin <= now_ns < end:  # a stall holds everything; then the newest wins
            while self._in and self._in[0][0] <= now_ns:
                self._delivered = self._in.popleft()[1]
        return self._delivered

    def _await_answer(self) -> None:
        """Waits (bounded) until the client holds an answer to the last target sent."""
        if self._awaited == 0:
            return
        deadline = time.monotonic() + LOCKSTEP_WAIT_S
        for _ in range(round(LOCKSTEP_WAIT_S / LOCKSTEP_POLL_S) + 1):
            latest = self.client.latest_solution()
            if (latest is not None and latest.sequence >= self._awaited) or time.monotonic() >= deadline:
                break
            time.sleep(LOCKSTEP_POLL_S)
        self._awaited = 0
