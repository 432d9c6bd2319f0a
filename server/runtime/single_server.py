"""One server per robot: a server refuses to start for a robot that another server already serves.

Two servers for one robot id and prefix would both answer every target (two configurations
for one robot) on one status key. Before it declares anything for its robots, pdq-server asks
for the liveliness token of each (``<p>/<r>/alive``, a bounded liveliness get); when one is
held, it asks that server's info queryable who it is (RobotInfo.server_*) and refuses to start
with an error naming the robot and the first server. The first server keeps serving untouched.

Two servers that pass the check together (started in the same few milliseconds, or on two
networks that are joined later) find each other at run time: each watches its robot's status
key (DuplicateWatch, at ticks), and the one that started later (larger start time, then larger
server id) stops: it withdraws its token and exits with an error naming the other. The earlier
one logs the other once and serves on.
"""

from __future__ import annotations

import os
import socket
import time
from dataclasses import dataclass

import zenoh

from pdqik.proto import encoding
from pdqik.proto.codec import decode_robot_info, decode_server_status
from pdqik.proto.errors import ProtocolError
from pdqik.proto.keys import RobotKeys
from pdqik.server.runtime.errors import RobotAlreadyServedError

#: How long the check waits for a token, and then for the holder's RobotInfo, s.
CHECK_TIMEOUT_S = 1.0


@dataclass(frozen=True, slots=True)
class ServerIdentity:
    """Who a server process is (RobotInfo.server_*).

    Attributes:
        server_id: "<host>:<pid>:<start unix ns>".
        host: Host name.
        pid: Process id.
        start_unix_ns: Start, wall clock, ns since 1970.
    """

    server_id: str
    host: str
    pid: int
    start_unix_ns: int

    @classmethod
    def of_this_process(cls) -> ServerIdentity:
        """The identity of the calling process, started now."""
        host, pid, start = socket.gethostname(), os.getpid(), time.time_ns()
        return cls(f"{host}:{pid}:{start}", host, pid, start)


def check_not_served(session: zenoh.Session, keys: RobotKeys, timeout_s: float = CHECK_TIMEOUT_S) -> None:
    """Raises RobotAlreadyServedError when some server holds ``keys.alive``.

    Args:
        session: The open session (nothing of this robot declared on it yet).
        keys: The robot's keys.
        timeout_s: Bound of each of the two waits, s.
    """
    holders = [r for r in session.liveliness().get(keys.alive, timeout=timeout_s) if r.ok is not None]
    if not holders:
        return
    raise RobotAlreadyServedError(
        f"robot {keys.robot_id!r} is already served under {keys.prefix}/{keys.robot_id}/* by "
        f"{_describe_holder(session, keys, timeout_s)}; one server per robot: stop that server "
        f"first, or serve this robot under another --prefix"
    )


def _describe_holder(session: zenoh.Session, keys: RobotKeys, timeout_s: float) -> str:
    """Who holds the token, from its info queryable ('a server that did not say who it is' if silent)."""
    for reply in session.get(keys.info, timeout=timeout_s):
        sample = reply.ok
        if sample is None:
            continue
        try:
            info = decode_robot_info(sample.payload.to_bytes())
        except ProtocolError as exc:
            return f"a server whose RobotInfo did not decode ({exc})"
        started = time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime(info.server_start_unix_ns / 1e9))
        return (
            f"server {info.server_id} (host {info.server_host}, pid {info.server_pid}, started {started} UTC)"
        )
    return f"a server that did not answer on {keys.info} within {timeout_s:g} s"


class DuplicateWatch:
    """Watches one robot's status key for another server's reports (call ``check`` at ticks).

    Args:
        session: The open session.
        keys: The robot's keys.
        identity: This server.

    Attributes:
        conflict: Why this server must stop (an earlier server serves the robot), or None.
        later: Ids of servers seen that started after this one (they stop themselves).
    """

    def __init__(self, session: zenoh.Session, keys: RobotKeys, identity: ServerIdentity) -> None:
        self.keys, self.identity = keys, identity
        self._status = session.declare_subscriber(keys.status, zenoh.handlers.RingChannel(16))
        self.conflict: str | None = None
        self.later: set[str] = set()

    def check(self) -> str | None:
        """Reads the status reports since the last call; returns ``conflict``."""
        sample = self._status.try_recv()
        while sample is not None:
            if encoding.matches(sample.encoding, encoding.SERVER_STATUS):
                self._seen(sample.payload.to_bytes())
            sample = self._status.try_recv()
        return self.conflict

    def _seen(self, data: bytes) -> None:
        try:
            status = decode_server_status(data)
        except ProtocolError:
            return
        me = self.identity
        if not status.server_id or status.server_id == me.server_id:
            return
        if (status.server_start_unix_ns, status.server_id) < (me.start_unix_ns, me.server_id):
            self.conflict = (
                f"robot {self.keys.robot_id!r} is also served under {self.keys.prefix}/"
                f"{self.keys.robot_id}/* by server {status.server_id}, which started first; one "
                f"server per robot: this one ({me.server_id}) stops"
            )
        else:
            self.later.add(status.server_id)
