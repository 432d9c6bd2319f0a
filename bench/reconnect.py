"""`pdq-bench reconnect`: faults through a router: the router, the server and a client killed
(SIGKILL) and restarted, while 1 kHz clients stream.

    pdq-bench reconnect [--outage-s 1] [--settle-s 2] [--json PATH]

A pdq-router listens on a free loopback port; pdq-server (the paper's robot and uniform4) and two
stream clients (stream_client.py, each a process of its own) run in client mode through it.
Client A steers the paper's robot through the whole run; client B, the one killed and
restarted, steers the other. In turn: the router
is killed, restarted after --outage-s, and the run settles for --settle-s; then the server;
then client B. Each side reconnects by itself. Per restart: the outage (kill to the first
fresh answer, a Solution to a target sent after the kill), the restarted process's start to
ready (the router's ready line, the server's liveliness token, the client's open session),
and ready to the first fresh answer (the target: <= READY_TARGET_MS). Client A's answers are
watched by a session of the bench's own (AnswerWatch, through the router): a fresh answer is one
whose target's client stamp is later than the kill (one clock, time.monotonic_ns, in every
process of the machine), and after the router's and the server's restart the run waits for it
(at most FRESH_TIMEOUT_S) before it settles, however long a loaded machine takes. Counts
reconcile: client A's sent = answered + superseded + rejected + lost; a lost target sent after
the newest one answered before a kill and before the first fresh answer is the outage's; the
others are lost outside the outages (the target: none); client B's new process loses none.
"""

from __future__ import annotations

import argparse
import contextlib
import tempfile
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import zenoh

from pdqik.bench.figures import write_figures
from pdqik.bench.served import ServedRobot
from pdqik.bench.stream_process import StreamProcess
from pdqik.common.polling import wait_for
from pdqik.common.processes import free_loopback_port
from pdqik.proto.codec import decode_solution
from pdqik.proto.errors import ProtocolError
from pdqik.proto.keys import RobotKeys
from pdqik.proto.router_process import RouterProcess
from pdqik.proto.transport import TransportOptions, open_from_options
from pdqik.server.core.robot import load_robot  # the robot file only: no solver is built here

ROBOTS = Path(__file__).resolve().parents[1] / "robots"
DEFAULT_ROBOT = ROBOTS / "paper3.toml"
#: Client B's robot, served by the same server process (two clients of one robot would pull it
#: two ways at once).
SECOND_ROBOT = ROBOTS / "uniform4.toml"
#: The issue's target: the first fresh answer within this long of the restarted process being ready, ms.
READY_TARGET_MS = 1000.0
#: How long the run waits for client A's first fresh answer after a restart, s (tens of ms on a
#: quiet machine; a restart that never brings one is the failure).
FRESH_TIMEOUT_S = 60.0
#: Answers AnswerWatch keeps at most (about 17 minutes at 1 kHz).
MAX_ARRIVALS = 1_000_000


@dataclass(frozen=True)
class Restart:
    """One kill and restart, as seen by the clients (times: time.monotonic_ns()).

    Attributes:
        kind: "router", "server" or "client".
        kill_ns: The killed process reaped (the stamp after SIGKILL returned: nothing sent
            later can reach it, however late a loaded machine delivered the signal).
        restart_ns: The new process's start.
        ready_ns: The new process ready (router: its ready line; server: its token;
            client: its session open).
        fresh_ns: The first fresh answer after it (0: none came).
    """

    kind: str
    kill_ns: int
    restart_ns: int
    ready_ns: int
    fresh_ns: int

    def figures(self) -> dict:
        """Its durations, ms (None where no fresh answer came)."""
        fresh = self.fresh_ns
        ready_to_fresh = (fresh - self.ready_ns) / 1e6 if fresh else None
        return {
            "kind": self.kind,
            "outage_ms": (fresh - self.kill_ns) / 1e6 if fresh else None,
            "restart_to_ready_ms": (self.ready_ns - self.restart_ns) / 1e6,
            "ready_to_fresh_ms": ready_to_fresh,
            "within_target": ready_to_fresh is not None and ready_to_fresh <= READY_TARGET_MS,
        }


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of `pdq-bench reconnect`."""
    p.add_argument("--robot", type=Path, default=DEFAULT_ROBOT, help="robot file (default paper3)")
    p.add_argument("--outage-s", type=float, default=1.0, help="time between a kill and the restart, s")
    p.add_argument("--settle-s", type=float, default=2.0, help="running after each restart, s")
    p.add_argument("--json", type=Path, default=None, metavar="PATH", help="write the figures here")


def first_fresh(arrivals: list[tuple[int, int]], kill_ns: int) -> int:
    """The arrival of the first answer to a target sent after ``kill_ns`` (0: none), from
    (arrival ns, target's send ns) pairs in arrival order."""
    return next((arrived for arrived, sent in arrivals if sent > kill_ns), 0)


def outage_start(arrivals: list[tuple[int, int]], kill_ns: int) -> int:
    """The send time of the newest target answered before ``kill_ns`` (0: none): a target sent
    later may have been in flight when the kill came."""
    return max((sent for arrived, sent in arrivals if arrived < kill_ns), default=0)


def lost_outside(lost_send_ns: list[int], outages: list[tuple[int, int]]) -> int:
    """Lost targets sent outside every outage (start, first fresh answer]."""
    return sum(1 for t in lost_send_ns if not any(start < t <= fresh for start, fresh in outages))


class AnswerWatch:
    """The answers to one robot's targets as a session of the bench's own sees them: when each
    arrived and when its target was sent (time.monotonic_ns; Zenoh's thread appends, one lock).

    Args:
        endpoint: The router's endpoint.
        robot_id: The robot whose solutions are watched (client A's: the only one steering it).
    """

    def __init__(self, endpoint: str, robot_id: str) -> None:
        self._lock = threading.Lock()
        self._arrivals: list[tuple[int, int]] = []
        self._session = open_from_options(TransportOptions(role="client", mode="client", connect=(endpoint,)))
        self._sub = self._session.declare_subscriber(RobotKeys.for_robot(robot_id).solution, self._arrived)

    def _arrived(self, sample: zenoh.Sample) -> None:
        now = time.monotonic_ns()
        try:
            sent = decode_solution(sample.payload.to_bytes()).client_send_time_ns
        except ProtocolError:
            return
        with self._lock:
            if len(self._arrivals) < MAX_ARRIVALS:
                self._arrivals.append((now, sent))

    def arrivals(self) -> list[tuple[int, int]]:
        """(arrival ns, target's send ns) of every answer so far, in arrival order."""
        with self._lock:
            return list(self._arrivals)

    def wait_fresh(self, kill_ns: int, timeout_s: float = FRESH_TIMEOUT_S) -> int:
        """Waits (bounded) for the first answer to a target sent after ``kill_ns``; its arrival
        (0: none came within timeout_s)."""
        return wait_for(lambda: first_fresh(self.arrivals(), kill_ns), timeout_s, 0.005) or 0

    def close(self) -> None:
        """Closes the session."""
        self._session.close()


def _settled(
    router: RouterProcess, server: ServedRobot, folder: Path, stack: contextlib.ExitStack
) -> tuple[StreamProcess, StreamProcess]:
    router.wait_ready()
    server.wait_serving()
    clients = (
        _owned(stack, StreamProcess(router.endpoint, folder, "a")),
        _owned(stack, _client_b(router.endpoint, folder, "b")),
    )
    for c in clients:
        c.wait_streaming()
    return clients


def _owned(stack: contextlib.ExitStack, client: StreamProcess) -> StreamProcess:
    """``client``, killed when ``stack`` closes unless it has ended by then (a failed run leaves
    no process behind)."""
    stack.callback(client.kill)
    return client


def _client_b(endpoint: str, folder: Path, name: str) -> StreamProcess:
    return StreamProcess(endpoint, folder, name, ["--robot-id", load_robot(SECOND_ROBOT).robot_id])


def _restart_router(router: RouterProcess, args: argparse.Namespace) -> tuple[int, int, int]:
    router.kill()
    kill = time.monotonic_ns()  # reaped: no target sent from now on can pass through it
    time.sleep(args.outage_s)
    router.restart()
    return kill, router.started_ns, router.wait_ready()


def _restart_server(server: ServedRobot, args: argparse.Namespace) -> tuple[int, int, int]:
    server.kill()
    kill = time.monotonic_ns()  # reaped: no target sent from now on can be answered by it
    time.sleep(args.outage_s)
    start = time.monotonic_ns()
    server.restart()
    return kill, start, server.wait_serving()


def run_reconnect(args: argparse.Namespace) -> dict:
    """Runs the three restarts; returns every figure."""
    robot_id = load_robot(args.robot).robot_id
    with tempfile.TemporaryDirectory(prefix="pdq-reconnect-") as tmp:
        folder = Path(tmp)
        endpoint = f"tcp/127.0.0.1:{free_loopback_port()}"
        with contextlib.ExitStack() as stack:
            router = stack.enter_context(RouterProcess(endpoint, folder / "router.log"))
            second = ["--robot", str(SECOND_ROBOT)]
            server = stack.enter_context(ServedRobot(args.robot, robot_id, second, router=endpoint))
            a, b = _settled(router, server, folder, stack)
            watch = AnswerWatch(endpoint, robot_id)
            stack.callback(watch.close)  # its session's callback thread would keep Python alive
            time.sleep(args.settle_s)
            timings = {"router": _restart_router(router, args)}
            watch.wait_fresh(timings["router"][0])
            time.sleep(args.settle_s)
            timings["server"] = _restart_server(server, args)
            watch.wait_fresh(timings["server"][0])
            time.sleep(args.settle_s)
            kill_b = b.kill()
            time.sleep(args.outage_s)
            b2 = _owned(stack, _client_b(endpoint, folder, "b2"))
            timings["client"] = (kill_b, b2.started_ns, b2.wait_ready())
            b2.wait_streaming()
            time.sleep(args.settle_s)
            got_a, got_b2 = a.stop(), b2.stop()
            arrivals = watch.arrivals()
        return _figures(timings, got_a, got_b2, arrivals)


def _figures(
    timings: dict[str, tuple[int, int, int]], got_a: dict, got_b2: dict, arrivals: list[tuple[int, int]]
) -> dict:
    restarts = [Restart(k, *timings[k], first_fresh(arrivals, timings[k][0])) for k in ("router", "server")]
    restarts.append(Restart("client", *timings["client"], got_b2["first_answer_ns"]))
    outages = [(outage_start(arrivals, r.kill_ns), r.fresh_ns) for r in restarts[:2] if r.fresh_ns]
    kill_b = timings["client"][0]
    a_gaps_after = [(after - before) / 1e6 for before, after in got_a["gaps_ns"] if after >= kill_b]
    return {
        "restarts": [r.figures() for r in restarts],
        "raw": [asdict(r) for r in restarts],
        "ready_target_ms": READY_TARGET_MS,
        "client_a": {
            "accounting": got_a["accounting"],
            "lost_outside_outages": lost_outside(got_a["lost_send_ns"], outages),
            "longest_gap_during_client_restart_ms": max(a_gaps_after, default=0.0),
            "round_trip_us": got_a["round_trip_us"],
        },
        "client_b_restarted": {"accounting": got_b2["accounting"], "lost": got_b2["accounting"]["lost"]},
    }


def _print(fig: dict) -> None:
    print("pdq-bench reconnect: router, server, client killed (SIGKILL) and restarted, through pdq-router")
    print(f"  {'restart':<8}{'outage':>10}{'start->ready':>14}{'ready->fresh answer':>21}")
    for r in fig["restarts"]:
        out, fresh = r["outage_ms"], r["ready_to_fresh_ms"]
        out_text = "-" if out is None else f"{out:.0f} ms"
        fresh_text = "none" if fresh is None else f"{fresh:.0f} ms"
        print(
            f"  {r['kind']:<8}{out_text:>10}{r['restart_to_ready_ms']:>11.0f} ms{fresh_text:>18}"
            f"   (target <= {fig['ready_target_ms']:g} ms)"
        )
    a, b = fig["client_a"], fig["client_b_restarted"]
    acc = a["accounting"]
    print(
        f"  client A: sent {acc['sent']}, answered {acc['answered']}, superseded {acc['superseded']}, "
        f"rejected {acc['rejected']}, lost {acc['lost']} ({a['lost_outside_outages']} outside the outages); "
        f"longest gap while B restarted {a['longest_gap_during_client_restart_ms']:.0f} ms"
    )
    print(f"  client B (restarted): {b['accounting']}")


def passed(fig: dict) -> bool:
    """Every restart got a fresh answer and no target was lost outside an outage."""
    return (
        all(r["ready_to_fresh_ms"] is not None for r in fig["restarts"])
        and fig["client_a"]["lost_outside_outages"] == 0
        and fig["client_b_restarted"]["lost"] == 0
    )


def run(args: argparse.Namespace) -> int:
    """Entry point of the sub-command: 0 when passed(), else 1."""
    fig = run_reconnect(args)
    _print(fig)
    write_figures(args.json, fig)
    return 0 if passed(fig) else 1
