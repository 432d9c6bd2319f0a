"""`pdq-loadtest`: K clients x R Hz x D seconds against N robots, with closed accounting.

By default it starts its own pdq-server on a free loopback port serving N copies of the paper's
robot (ids lt0, lt1, ...) and stops it at the end; --connect ENDPOINT targets an existing
deployment (robot ids from --robot-ids). Client i steers robot i mod N from its own process with
its own Zenoh session, a paced sender and its own receive path; each client's sequence numbers
live in their own range, so that several clients of one robot can tell their answers apart.

Per client and in total: sent = answered + superseded + lost, round trip p50/p99/p99.9/max, and
the servers' own deadline figures from their ServerStatus. A client's ``missed`` counts the
DEADLINE_MISSED answers it received and ``expired`` its EXPIRED ones, the statuses the server
counts in its own ``missed`` and ``expired``; the server's figures are larger by the answers that
did not reach these clients (lost, or another client's). --ramp raises the rate until a step is
not sustainable and reports the highest sustainable rate: a step is sustainable when (misses +
lost) / sent <= --miss-threshold, superseded / sent <= --superseded-threshold (an answer for
nearly every target, not only for the newest of a queue) and the clients reached
--min-achieved of the asked rate.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from pdqik.common.processes import free_loopback_port, stop_child
from pdqik.common.progress import Progress
from pdqik.common.statistics import histogram_percentiles

if TYPE_CHECKING:
    from pdqik.proto import pdqik_pb2 as pb

REPO_ROBOT = Path(__file__).resolve().parents[2] / "robots" / "paper3.toml"
# Load clients pace by sleeping only: K spinning clients would take the CPU the server needs
# (5 clients spinning 200 us per 1 ms tick are a whole core of this 2-core machine).
LOAD_SPIN_NS = 0
#: How long the load test waits for the server it started itself to listen and declare every
#: robot's token, s (imports and warm-up; many times the quiet machine's second under load).
OWN_SERVER_START_S = 90.0


@dataclass(frozen=True)
class ClientJob:
    """One client's work (picklable: it crosses into the client's process)."""

    index: int
    robot_id: str
    endpoint: str
    rate_hz: float
    seconds: float
    total_length_mm: float
    drain_s: float = 0.5
    config_file: Path | None = None  # a Zenoh configuration (TLS, user/password), or None


def client_worker(job: ClientJob) -> dict:
    """Runs one paced client in this process; returns its accounting and round trips (us)."""
    from pdqik.client.connection import ClientOptions, RobotClient
    from pdqik.common.clock import PeriodicSchedule
    from pdqik.common.target_paths import circle
    from pdqik.proto.pose import Pose
    from pdqik.proto.transport import TransportOptions
    from pdqik.proto.zenoh_logging import init_zenoh_logging

    init_zenoh_logging()  # a process of its own: RUST_LOG reaches it through the environment
    transport = TransportOptions(
        role="client", mode="client", config_file=job.config_file, connect=(job.endpoint,)
    )
    opts = ClientOptions(robot_id=job.robot_id, transport=transport, client_id=f"load{job.index}")
    poses = circle(job.total_length_mm, step_mm=0.01).poses().tolist()
    with RobotClient(opts) as client:
        client.wait_for_server(10.0)
        sched = PeriodicSchedule(job.rate_hz)
        end = sched.next_deadline_ns + int(job.seconds * 1e9)
        k = 0
        while sched.next_deadline_ns < end:
            sched.wait(LOAD_SPIN_NS, yield_gil=True)
            client.send_target(Pose.from_sequence(poses[k % len(poses)]))
            k += 1
        time.sleep(job.drain_s)
        acc = client.accounting()
        return {
            "index": job.index,
            "robot_id": job.robot_id,
            "rate_hz": job.rate_hz,
            **acc,
            "missed": client.deadline_missed,  # as the server's "missed"
            "expired": client.inbox.counts["expired"],  # as the server's "expired"
            "skipped_ticks": sched.skipped,
            "round_trip_histogram": client.round_trips.histogram(),
        }


def write_robot_files(folder: Path, count: int, source: Path = REPO_ROBOT) -> list[Path]:
    """count copies of a robot file with ids lt0, lt1, ... (one server, several robots)."""
    text = source.read_text(encoding="utf-8")
    lines = [ln for ln in text.splitlines() if not ln.startswith("id = ")]
    paths = []
    for i in range(count):
        path = folder / f"lt{i}.toml"
        path.write_text(f'id = "lt{i}"\n' + "\n".join(lines) + "\n", encoding="utf-8")
        paths.append(path)
    return paths


class OwnServer:
    """A pdq-server child process on a free loopback port (context manager; always stopped)."""

    def __init__(self, robots: int, rate_hz: float, extra: list[str] | None = None) -> None:
        self._tmp = tempfile.TemporaryDirectory(prefix="pdq-loadtest-")
        folder = Path(self._tmp.name)
        self.robot_ids = [f"lt{i}" for i in range(robots)]
        self.endpoint = f"tcp/127.0.0.1:{free_loopback_port()}"
        self.stats_path = folder / "server-stats.json"
        cmd = [
            sys.executable,
            "-m",
            "pdqik.server.runtime.app",
            "--listen",
            self.endpoint,
            "--rate",
            str(rate_hz),
            "--stats-json",
            str(self.stats_path),
            "--log-every-s",
            "0",
        ]
        for f in write_robot_files(folder, robots):
            cmd += ["--robot", str(f)]
        self.proc = subprocess.Popen(cmd + (extra or []), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)

    def __enter__(self) -> OwnServer:
        return self

    def __exit__(self, *_exc) -> None:
        self.stop()

    def stop(self) -> dict:
        """SIGTERM, wait (bounded), and the server's whole-run statistics if it wrote them."""
        stop_child(self.proc, timeout_s=10.0)
        stats = json.loads(self.stats_path.read_text()) if self.stats_path.exists() else {}
        self._tmp.cleanup()
        return stats


def run_clients(jobs: list[ClientJob], progress: bool = True) -> list[dict]:
    """Runs every job in its own process (spawned) and returns their results in order."""
    ctx = mp.get_context("spawn")
    with ctx.Pool(len(jobs)) as pool:
        pending = pool.map_async(client_worker, jobs)
        seconds = max(j.seconds for j in jobs)
        start = time.monotonic()
        # the clients' start-up and drain take about 3 s besides their run
        with Progress(round(seconds + 3.0), "pdq-loadtest", unit="s", enabled=progress) as bar:
            while not pending.ready():
                pending.wait(0.5)
                elapsed = min(round(time.monotonic() - start), round(seconds + 3.0))
                bar.advance(elapsed - bar.done)
        return pending.get(timeout=5)


class StatusWatch:
    """The newest ServerStatus of every robot, from a session of the load test's own (configured
    by ``config_file`` when given: TLS, user/password)."""

    def __init__(
        self,
        endpoint: str,
        robot_ids: list[str],
        config_file: Path | None = None,
        open_timeout_s: float | None = None,
    ) -> None:
        from pdqik.proto.keys import RobotKeys
        from pdqik.proto.transport import DEFAULT_OPEN_TIMEOUT_S, TransportOptions, open_from_options

        self.latest: dict[str, pb.ServerStatus] = {}
        transport = TransportOptions(
            role="client", mode="client", config_file=config_file, connect=(endpoint,)
        )
        self._session = open_from_options(transport, timeout_s=open_timeout_s or DEFAULT_OPEN_TIMEOUT_S)
        self._keys = [RobotKeys.for_robot(r) for r in robot_ids]
        self._subs = [self._session.declare_subscriber(k.status, self._cb) for k in self._keys]

    def wait_alive(self, timeout_s: float) -> None:
        """Waits until every robot's liveliness token is declared (bounded).

        Raises:
            pdqik.client.errors.ServerAbsentError: some robot had none after timeout_s.
        """
        import zenoh

        from pdqik.client.errors import ServerAbsentError

        deadline = time.monotonic() + timeout_s
        for keys in self._keys:
            alive = self._session.liveliness().declare_subscriber(
                keys.alive, zenoh.handlers.FifoChannel(16), history=True
            )
            try:
                while alive.try_recv() is None:
                    if time.monotonic() >= deadline:
                        raise ServerAbsentError(
                            f"no server declared {keys.alive} within {timeout_s:g} s of the load "
                            "test's own server starting; see its log line above"
                        )
                    time.sleep(0.01)
            finally:
                alive.undeclare()

    def _cb(self, sample) -> None:
        from pdqik.proto.errors import ProtocolError
        from pdqik.proto.messages import decode_server_status

        try:
            msg = decode_server_status(sample.payload.to_bytes())
        except ProtocolError:
            return
        self.latest[msg.robot_id] = msg

    def snapshot(self) -> dict[str, dict]:
        """Per robot: its counters and receive-to-publish percentiles (us)."""
        out = {}
        for rid, m in self.latest.items():
            r2p = m.receive_to_publish
            out[rid] = {
                "received": m.received,
                "answered": m.answered,
                "superseded": m.superseded,
                "rejected": m.rejected,
                "missed": m.missed,
                "expired": m.expired,
                "missed_gc": m.missed_gc,
                "missed_solver": m.missed_solver,
                "missed_scheduling": m.missed_scheduling,
                "receive_to_publish_us": {
                    "p50": r2p.p50_us,
                    "p99": r2p.p99_us,
                    "p999": r2p.p999_us,
                    "max": r2p.max_us,
                },
            }
        return out

    def close(self) -> None:
        """Closes the session."""
        self._session.close()


def summarise(results: list[dict], before: dict, after: dict) -> dict:
    """Per-client and total figures of one step; server counters as deltas over the step."""
    keys = ("sent", "answered", "superseded", "rejected", "lost", "missed", "expired")
    clients = [
        {
            "index": r["index"],
            "robot_id": r["robot_id"],
            "rate_hz": r["rate_hz"],
            "targets": {k: r[k] for k in keys},
            "round_trip_us": _percentiles_of([r["round_trip_histogram"]]),
            "skipped_ticks": r["skipped_ticks"],
        }
        for r in results
    ]
    total = {k: sum(r[k] for r in results) for k in keys}
    servers = {}
    for rid, a in after.items():
        b = before.get(rid, {})
        servers[rid] = {
            **{
                k: a[k] - b.get(k, 0)
                for k in (
                    "received",
                    "answered",
                    "superseded",
                    "rejected",
                    "missed",
                    "expired",
                    "missed_gc",
                    "missed_solver",
                    "missed_scheduling",
                )
            },
            "receive_to_publish_us": a["receive_to_publish_us"],
        }
    return {
        "targets": total,
        "round_trip_us": _percentiles_of([r["round_trip_histogram"] for r in results]),
        "clients": clients,
        "servers": servers,
        "accounting_closes": all(
            c["targets"]["sent"]
            == c["targets"]["answered"]
            + c["targets"]["superseded"]
            + c["targets"]["rejected"]
            + c["targets"]["lost"]
            for c in clients
        ),
    }


def _percentiles_of(histograms: list[dict]) -> dict[str, float]:
    """p50, p99, p999 and max (us) of pooled round-trip histograms (NaN when empty)."""
    p = histogram_percentiles(histograms)
    return {"p50": p.p50_us, "p99": p.p99_us, "p999": p.p999_us, "max": p.max_us}


def run_step(
    endpoint: str,
    robot_ids: list[str],
    clients: int,
    rate_hz: float,
    seconds: float,
    *,
    total_length_mm: float,
    watch: StatusWatch,
    progress: bool = True,
    config_file: Path | None = None,
) -> dict:
    """One load step: every client at rate_hz for seconds; returns summarise()'s figures."""
    robots = [robot_ids[i % len(robot_ids)] for i in range(clients)]
    jobs = [
        ClientJob(i, robot, endpoint, rate_hz, seconds, total_length_mm, config_file=config_file)
        for i, robot in enumerate(robots)
    ]
    time.sleep(0.3)  # a status report per robot before the step
    before = watch.snapshot()
    results = run_clients(jobs, progress)
    time.sleep(0.3)
    step = summarise(results, before, watch.snapshot())
    step["rate_hz"] = rate_hz
    step["seconds"] = seconds
    return step


def miss_fraction(step: dict) -> float:
    """(DEADLINE_MISSED + EXPIRED answers + lost) / sent over one step."""
    t = step["targets"]
    return (t["missed"] + t.get("expired", 0) + t["lost"]) / t["sent"] if t["sent"] else 1.0
