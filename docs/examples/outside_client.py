"""A pdqik client written from proto/pdqik.proto and docs/protocol.md alone: eclipse-zenoh and the
code protoc generates from the .proto, nothing of pdqik.

    python -m grpc_tools.protoc -Iproto --python_out=gen proto/pdqik.proto
    python docs/examples/outside_client.py --generated gen --connect tcp/127.0.0.1:7447

It waits for the robot's server, asks for the robot's geometry, brings the robot to the start of
an arc, streams the arc at about 1 kHz, and checks every answer that is its own against a forward
kinematics and cable model written here from the contract's text. Then it tries the error path (a
NaN target, a repeated sequence) and two one-shot solves (reachable, unreachable). It prints a
JSON summary and exits 0 when every check held, 1 otherwise.

The arc is paced like a haptic loop: a target late by more than a period is sent late, never
followed by a burst that catches up (the robot would be asked to move faster than the arc).
With ``--window N`` at most N targets are unanswered at a time (the stream waits for room): its
Target publisher drops a target when the transmit queue is full (congestion control DROP, as the
contract asks), which a loaded machine causes; with a few in flight no queue can fill, so every
target gets its fate and "lost" is the server's doing only.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import secrets
import sys
import time
from pathlib import Path

import zenoh

HERE = Path(__file__).resolve().parent
ENC = "application/protobuf;pdqik.v2."


def rotate(q, v):
    """v turned by the unit quaternion q = (w, x, y, z)."""
    w, x, y, z = q
    tx, ty, tz = 2 * (y * v[2] - z * v[1]), 2 * (z * v[0] - x * v[2]), 2 * (x * v[1] - y * v[0])
    return (
        v[0] + w * tx + y * tz - z * ty,
        v[1] + w * ty + z * tx - x * tz,
        v[2] + w * tz + x * ty - y * tx,
    )


def mul(a, b):
    """Hamilton product a b."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def tip(info, sol):
    """Tip position (mm) and quaternion of a Solution's sections: each an arc of length L bent by
    theta in the plane phi, Rz(phi) Ry(theta) Rz(-phi), chained base to tip (pdqik.proto)."""
    p, q = (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)
    for geometry, s in zip(info.sections, sol.sections, strict=True):
        th, ph, length = s.theta_rad, s.phi_rad, geometry.length_mm
        # (L / theta) (1 - cos theta) written as (L / theta) 2 sin^2(theta / 2): no cancellation
        side = length * 2 * math.sin(th / 2) ** 2 / th if th else 0.0
        up = length * math.sin(th) / th if th else length
        t = (side * math.cos(ph), side * math.sin(ph), up)
        p = tuple(a + b for a, b in zip(p, rotate(q, t), strict=True))
        q = mul(q, (math.cos(th / 2), -math.sin(ph) * math.sin(th / 2), math.cos(ph) * math.sin(th / 2), 0.0))
    return p, q


def cables(info, sol):
    """Every cable's displacement, mm, positive = pulled: r_i sum_{k<=i} theta_k cos(phi_k - sigma_ij)."""
    out = []
    for i, g in enumerate(info.sections):
        for j in range(g.cable_count):
            sigma = g.cable_offset_rad + 2 * math.pi * j / g.cable_count
            bend = sum(s.theta_rad * math.cos(s.phi_rad - sigma) for s in sol.sections[: i + 1])
            out.append(g.cable_radius_mm * bend)
    return out


def angle(a, b):
    """Rotation angle between two unit quaternions, rad (atan2 of the relative rotation: exact near 0)."""
    w, x, y, z = mul((a[0], -a[1], -a[2], -a[3]), b)
    return 2 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w))


class Client:
    """One robot's keys on a session, this client's id and sequence."""

    def __init__(self, pb, session, prefix, robot_id):
        self.pb, self.session, self.robot = pb, session, robot_id
        self.key = f"{prefix}/{robot_id}"
        self.client_id, self.sequence = secrets.token_hex(8), 0
        self.sent = {}  # sequence -> commanded tip position, mm
        self.unresolved = set()  # sequences sent and not yet answered, superseded or rejected
        fifo = zenoh.handlers.FifoChannel
        self.solutions = session.declare_subscriber(f"{self.key}/solution", fifo(1 << 16))
        self.errors = session.declare_subscriber(f"{self.key}/error", fifo(1 << 12))
        self.pub = session.declare_publisher(
            f"{self.key}/target",
            encoding=zenoh.Encoding(ENC + "Target"),
            congestion_control=zenoh.CongestionControl.DROP,
            express=True,
        )

    def target(self, xyz, quat=(1.0, 0.0, 0.0, 0.0), sequence=None) -> bytes:
        if sequence is None:
            self.sequence += 1
            self.unresolved.add(self.sequence)
        x, y, z = xyz
        self.sent[self.sequence if sequence is None else sequence] = xyz
        return self.pb.Target(
            protocol_version=self.pb.PROTOCOL_VERSION_CURRENT,
            robot_id=self.robot,
            sequence=self.sequence if sequence is None else sequence,
            client_send_time_ns=time.monotonic_ns(),
            x_mm=x, y_mm=y, z_mm=z, qw=quat[0], qx=quat[1], qy=quat[2], qz=quat[3],
            client_id=self.client_id,
        ).SerializeToString()  # fmt: skip

    def mine(self, handler, message):
        """Every sample of ``handler`` now, decoded, that carries this client's id."""
        out = []
        while (sample := handler.try_recv()) is not None:
            assert str(sample.encoding) == ENC + message.DESCRIPTOR.name, sample.encoding
            msg = message.FromString(sample.payload.to_bytes())
            if msg.client_id == self.client_id:
                out.append(msg)
                self.unresolved.discard(msg.sequence)
                self.unresolved.difference_update(getattr(msg, "superseded_sequences", ()))
        return out

    def in_flight(self, since: int) -> int:
        """Targets from sequence ``since`` on sent and not yet answered, superseded or rejected."""
        return sum(1 for q in self.unresolved if q >= since)

    def query(self, leaf, payload=None):
        """(ok, message) of the one reply to a query on ``leaf``."""
        for reply in self.session.get(f"{self.key}/{leaf}", payload=payload, timeout=5.0):
            ok = reply.ok is not None
            sample = reply.ok if ok else reply.err
            name = str(sample.encoding).removeprefix(ENC)
            return ok, getattr(self.pb, name).FromString(sample.payload.to_bytes())
        raise RuntimeError(f"no reply on {self.key}/{leaf}")


def wait_alive(session, key, timeout_s=60.0):
    alive = session.liveliness().declare_subscriber(
        f"{key}/alive", zenoh.handlers.FifoChannel(8), history=True
    )
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        sample = alive.try_recv()
        if sample is not None and sample.kind == zenoh.SampleKind.PUT:
            return
        time.sleep(0.01)
    raise RuntimeError(f"no server holds {key}/alive within {timeout_s:g} s")


def stream(client, poses, rate_hz, answers, errors, *, window=0, room_timeout_s=60.0):
    """Puts every pose at rate_hz (at most ``window`` of them unanswered, when > 0); collects
    this client's answers on the way."""
    period, deadline, first = 1.0 / rate_hz, time.perf_counter(), client.sequence + 1
    for xyz in poses:
        room_by = time.monotonic() + room_timeout_s
        while window and client.in_flight(first) >= window and time.monotonic() < room_by:
            answers += client.mine(client.solutions, client.pb.Solution)
            errors += client.mine(client.errors, client.pb.ErrorReply)
            time.sleep(0.0005)
        client.pub.put(client.target(xyz))
        answers += client.mine(client.solutions, client.pb.Solution)
        errors += client.mine(client.errors, client.pb.ErrorReply)
        deadline = max(deadline + period, time.perf_counter())  # late: on from now, no burst
        time.sleep(max(0.0, deadline - time.perf_counter()))


def run(args, pb) -> dict:
    config = zenoh.Config.from_file(str(args.config))
    config.insert_json5("connect/endpoints", json.dumps([args.connect]))
    with zenoh.open(config) as session:
        client = Client(pb, session, args.prefix, args.robot)
        wait_alive(session, client.key)
        ok, info = client.query("info")
        deadline = time.monotonic() + 10.0
        while not client.pub.matching_status.matching and time.monotonic() < deadline:
            time.sleep(0.01)  # the server's subscriber may be announced after its token
        length = info.total_length_mm
        radius, height = 0.12 * length, 0.9 * length
        start = (radius, 0.0, height)
        answers, errors = [], []
        for _ in range(5000):  # the approach: the robot moves there within its motion limits
            stream(client, [start], 1000.0, answers, errors)
            if answers and answers[-1].status == pb.STATUS_OK:
                break
        first = client.sequence + 1
        steps = [a * 0.01 / radius for a in range(args.targets)]  # 0.01 mm per target, the paper's step
        stream(
            client,
            [(radius * math.cos(a), radius * math.sin(a), height) for a in steps],
            1000.0,
            answers,
            errors,
            window=args.window,
        )
        time.sleep(0.5)
        answers += client.mine(client.solutions, pb.Solution)
        errors += client.mine(client.errors, pb.ErrorReply)
        last = client.sequence
        mine = [a for a in answers if a.sequence >= first], [e for e in errors if e.sequence >= first]
        report = judge(pb, info, *mine, client.sent, (first, last))
        report["info_ok"] = ok and len(info.sections) > 0
        report["error_path"] = error_path(client)
        report["solves"] = solves(client, start, length)
    return report


def judge(pb, info, answers, errors, sent, span) -> dict:
    """The stream's figures and checks: statuses, sequences, accounting, kinematics, cables."""
    first, last = span
    superseded = [s for a in answers for s in a.superseded_sequences]
    sequences = [a.sequence for a in answers]
    tip_err = ori_err = cable_err = target_err = 0.0
    for a in answers:
        p, q = tip(info, a)
        tip_err = max(tip_err, math.dist(p, (a.x_mm, a.y_mm, a.z_mm)))
        ori_err = max(ori_err, angle(q, (a.qw, a.qx, a.qy, a.qz)))
        got = [c for s in a.sections for c in s.cable_displacement_mm]
        cable_err = max(cable_err, *(abs(u - v) for u, v in zip(got, cables(info, a), strict=True)))
        if a.status == pb.STATUS_OK:  # at the target: our own kinematics puts the tip there
            target_err = max(target_err, math.dist(p, sent[a.sequence]))
    statuses = {}
    for a in answers:
        statuses[pb.Status.Name(a.status)] = statuses.get(pb.Status.Name(a.status), 0) + 1
    sent = last - first + 1
    return {
        "sent": sent,
        "answered": len(answers),
        "superseded": len(superseded),
        "rejected": len(errors),
        "lost": sent - len(answers) - len(superseded) - len(errors),
        "statuses": statuses,
        "sequences_increase": all(b > a for a, b in itertools.pairwise(sequences)),
        "superseded_are_own_and_older": all(first <= s <= last for s in superseded),
        "tip_error_mm_max": tip_err,
        "tip_orientation_error_rad_max": ori_err,
        "cable_error_mm_max": cable_err,
        "ok_tip_to_target_mm_max": target_err,
    }


def error_path(client) -> dict:
    """A NaN target and a repeated sequence: each answered by an ErrorReply of this client."""
    pb, out = client.pb, {}
    for name, payload, sequence in (
        ("nan", client.target((math.nan, 0.0, 100.0)), client.sequence),
        ("repeat", client.target((0.0, 0.0, 150.0), sequence=1), 1),
    ):
        client.pub.put(payload)
        deadline, got = time.monotonic() + 5.0, []
        while not got and time.monotonic() < deadline:
            got = [e for e in client.mine(client.errors, pb.ErrorReply) if e.sequence == sequence]
            time.sleep(0.005)
        out[name] = pb.Status.Name(got[0].status) if got else "no answer"
    return out


def solves(client, start, length) -> dict:
    """One-shot solves: a reachable pose, and one beyond the robot's length (a Solution, not an error)."""
    out = {}
    for name, xyz in (("reachable", start), ("unreachable", (0.0, 0.0, 2 * length))):
        ok, msg = client.query("solve", client.target(xyz))
        out[name] = {"reply": "ok" if ok else "err", "status": client.pb.Status.Name(msg.status)}
    return out


def passed(report) -> bool:
    return (
        report["info_ok"]
        and report["lost"] == 0
        and report["answered"] > 0
        and report["sequences_increase"]
        and report["superseded_are_own_and_older"]
        and report["tip_error_mm_max"] < 1e-6
        and report["tip_orientation_error_rad_max"] < 1e-9
        and report["cable_error_mm_max"] < 1e-9
        and report["ok_tip_to_target_mm_max"] < 1e-3
        and report["error_path"] == {"nan": "STATUS_INVALID_TARGET", "repeat": "STATUS_SUPERSEDED"}
        and report["solves"]["reachable"] == {"reply": "ok", "status": "STATUS_OK"}
        and report["solves"]["unreachable"] == {"reply": "ok", "status": "STATUS_UNREACHABLE"}
    )


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--generated", type=Path, required=True, help="folder holding the generated pdqik_pb2.py")
    p.add_argument("--connect", default="tcp/127.0.0.1:7447", help="where pdq-server listens")
    p.add_argument(
        "--config",
        type=Path,
        default=HERE.parents[1] / "proto" / "zenoh-client.json5",
        help="Zenoh configuration to start from (default: pdqik's client configuration)",
    )
    p.add_argument("--prefix", default="pdq", help="the server's key prefix")
    p.add_argument("--robot", default="paper3", help="the robot id")
    p.add_argument("--targets", type=int, default=2000, help="targets along the arc, 0.01 mm apart")
    p.add_argument(
        "--window", type=int, default=0, help="targets unanswered at a time at most (default 0: no limit)"
    )
    args = p.parse_args()
    sys.path.insert(0, str(args.generated))
    import pdqik_pb2  # the generated code: the only message code this client has

    zenoh.init_log_from_env_or("error")
    report = run(args, pdqik_pb2)
    report["passed"] = passed(report)
    print(json.dumps(report, indent=2))
    return 0 if report["passed"] else 1


if __name__ == "__main__":
    sys.exit(main())
