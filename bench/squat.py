"""`pdq-bench attack --kind squat`: client ids that never steer try to hold every slot of a robot.

Two phases against one server (its default cap, 8 clients):

1. **Squatters**: ``SQUATTERS`` ids each put a Target now and then (every --squat-period-s, 5 s
   by default): half of them sequence 0 (never accepted: refused by name, no slot), the others a
   valid target with a rising sequence (accepted: a client that moves the robot once in a while,
   whose slot a newcomer takes once it has been silent for 1 s). A new pdq-haptic, the real
   program, then streams the paper's circle beside them: it must be served (exit 0, answers).
2. **Eight operators**: eight RobotClients steer (each puts a target just before each of the
   ninth's, about every 2 ms), and a ninth approaches: it must be told BUSY by name
   (ServerBusyError naming the cap), never "server absent".
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import zenoh

from pdqik.bench.served import ServedRobot
from pdqik.bench.stream_client import APPROACH_TIMEOUT_S
from pdqik.client.connection import ClientOptions, RobotClient
from pdqik.client.errors import ClientError, ServerBusyError
from pdqik.proto import encoding
from pdqik.proto.codec import decode_error_reply, encode_target
from pdqik.proto.pose import Pose
from pdqik.proto.status import WireStatus
from pdqik.proto.transport import TransportOptions

#: Squatting ids (the issue's case: seven, one fewer than the cap).
SQUATTERS = 7
#: The operators of phase 2: as many as the server's default cap.
OPERATORS = 8
#: How long the ninth client of phase 2 is given to be answered or refused, s (a BUSY reply
#: comes within milliseconds on a quiet machine).
NINTH_TIMEOUT_S = 30.0
#: pdq-haptic's run beside the squatters, s.
VICTIM_S = 3.0
#: A pose every robot of the repo reaches (the straight tip, a little lower), as a fraction of L.
_HEIGHT = 0.9


def _squat(served: ServedRobot, period_s: float, stop: threading.Event, replies: dict) -> None:
    """The squatters' loop: each id puts one target per period until ``stop``; counts its replies."""
    session = served.session()
    try:
        keys = served.keys
        errors = session.declare_subscriber(keys.error, zenoh.handlers.FifoChannel(1 << 12))
        pub = session.declare_publisher(keys.target, encoding=encoding.TARGET)
        pose, sequence = Pose((0.0, 0.0, 100.0)), 0
        while not stop.is_set():
            sequence += 1
            for k in range(SQUATTERS):
                seq = 0 if k % 2 == 0 else sequence
                pub.put(encode_target(keys.robot_id, seq, pose, time.monotonic_ns(), f"squat{k}"))
            stop.wait(period_s)
        sample = errors.try_recv()
        while sample is not None:
            err = decode_error_reply(sample.payload.to_bytes())
            if err.client_id.startswith("squat"):
                name = WireStatus(err.status).name
                replies[name] = replies.get(name, 0) + 1
            sample = errors.try_recv()
    finally:
        session.close()


def _victim(served: ServedRobot) -> dict:
    """pdq-haptic (the real program) on the circle for VICTIM_S, its exit status and summary."""
    with tempfile.TemporaryDirectory(prefix="pdq-squat-") as tmp:
        out = Path(tmp) / "haptic.json"
        cmd = [sys.executable, "-m", "pdqik.client.haptic.cli", "--robot-id", served.keys.robot_id]
        cmd += ["--mode", "client", "--connect", served.endpoint, "--loop-path", "--seconds", str(VICTIM_S)]
        cmd += ["--quiet", "--json", str(out)]
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=180.0, check=False)
        summary = json.loads(out.read_text()) if out.exists() else {}
    return {"exit_status": done.returncode, "stderr_tail": done.stderr[-600:], "summary": summary}


def _operators(served: ServedRobot, length_mm: float) -> dict:
    """Phase 2: eight clients steer, a ninth approaches; how the ninth is refused."""
    transport = TransportOptions(role="client", mode="client", connect=(served.endpoint,))
    clients = [
        RobotClient(ClientOptions(served.keys.robot_id, transport=transport)) for _ in range(OPERATORS + 1)
    ]
    pose = Pose((0.0, 0.0, _HEIGHT * length_mm))
    try:
        for c in clients:
            c.wait_for_server(30.0)
        for c in clients[:OPERATORS]:
            c.approach(pose, timeout_s=APPROACH_TIMEOUT_S)
        refused = _ninth(clients[:OPERATORS], clients[OPERATORS], pose)
        return {
            "operators": OPERATORS,
            "ninth": refused,
            "told_busy": refused["kind"] == ServerBusyError.__name__,
        }
    finally:
        for c in clients:
            c.close()


def _ninth(operators: list[RobotClient], ninth: RobotClient, pose: Pose) -> dict:
    """How the ninth client fares while the eight steer: each round the eight put a target and
    then the ninth (from this one thread, so that when the ninth's target arrives none of the
    eight has been silent for the second after which a slot yields, however long the machine
    stalls this process), until the ninth is answered or refused (at most NINTH_TIMEOUT_S);
    then its approach() reports it: BUSY by name, or served."""
    deadline = time.monotonic() + NINTH_TIMEOUT_S
    while time.monotonic() < deadline and ninth.inbox.last_error is None and ninth.latest_solution() is None:
        for c in operators:
            c.send_target(pose)
        ninth.send_target(pose)
        time.sleep(0.002)
    for c in operators:
        c.send_target(pose)
    refused_only = isinstance(ninth.inbox.last_error, ServerBusyError) and ninth.latest_solution() is None
    try:
        ninth.approach(pose, timeout_s=0.0 if refused_only else 10.0)
    except ClientError as exc:
        return {"kind": type(exc).__name__, "message": str(exc)}
    return {"kind": "served", "message": ""}


def run_squat(served: ServedRobot, length_mm: float, period_s: float = 5.0) -> dict:
    """Both phases against ``served``; their figures."""
    stop, replies = threading.Event(), dict[str, int]()
    squatter = threading.Thread(target=_squat, args=(served, period_s, stop, replies), daemon=True)
    squatter.start()
    time.sleep(0.5)  # every squatter has put its first target
    victim = _victim(served)
    stop.set()
    squatter.join(timeout=period_s + 10.0)
    s = victim["summary"]
    served_ok = victim["exit_status"] == 0 and s.get("answered", 0) > 0
    return {
        "squatters": SQUATTERS,
        "squat_period_s": period_s,
        "squatters_replies": replies,
        "victim": {
            "exit_status": victim["exit_status"],
            "served": served_ok,
            "sent": s.get("sent", 0),
            "answered": s.get("answered", 0),
            "rejected": s.get("rejected", 0),
            "answered_fraction": s.get("answered_fraction", 0.0),
            "stderr_tail": "" if served_ok else victim["stderr_tail"],
        },
        "eight_operators": _operators(served, length_mm),
    }


def print_figures(fig: dict) -> None:
    """The two phases' lines."""
    v, ops = fig["victim"], fig["eight_operators"]
    every = f"{fig['squat_period_s']:g} s"
    print(
        f"pdq-bench attack --kind squat: {fig['squatters']} ids put a target every {every} "
        f"(their replies: {fig['squatters_replies'] or 'none'})"
    )
    share = f"{100 * v['answered_fraction']:.1f} %"
    print(
        f"  a new pdq-haptic beside them: {'served' if v['served'] else 'NOT served'} "
        f"(exit {v['exit_status']}): sent {v['sent']}, answered {v['answered']} ({share}), "
        f"rejected {v['rejected']}"
    )
    ninth = ops["ninth"]
    print(f"  a ninth client beside {ops['operators']} steering: {ninth['kind']}: {ninth['message']}")


def run_scenario(served: ServedRobot, length_mm: float, args) -> dict:
    """`pdq-bench attack --kind squat` against ``served``."""
    return run_squat(served, length_mm, period_s=args.squat_period_s)
