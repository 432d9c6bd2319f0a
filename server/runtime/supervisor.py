"""Runs the plan of workers.py: the router, the workers, their supervision, their merged stats.

Start order: the router (when the parent starts one; it must route before a worker connects),
then every worker (a pdq-server child in client mode; each logs its own start-up and its
"serving" lines to the parent's stderr, their robot ids telling them apart). Workers and router
are tied to the parent (prctl PDEATHSIG): a parent that dies, even by SIGKILL, takes them with it.

While serving, the parent polls its children every POLL_S. A child that ends while nobody asked it
to is a failure: the parent stops the others and exits EXIT_FAILURE, naming that worker (or the
router) and its exit status. SIGINT and SIGTERM are passed on to every worker; once they have
stopped (each bounded by STOP_TIMEOUT_S, then killed) the router is stopped, and ``--stats-json``
gets the merged statistics: every robot under ``robots`` as from a single server, and per worker
its pid, CPU, exit status, command line, its own loop figures and CPU time.
"""

from __future__ import annotations

import argparse
import json
import logging
import resource
import signal
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from pdqik.common.cli import EXIT_FAILURE, EXIT_OK
from pdqik.common.processes import die_with_parent, stop_child
from pdqik.proto.router_process import ROUTER_START_TIMEOUT_S, RouterProcess, RouterStartError
from pdqik.server.core.robot import RobotModel
from pdqik.server.runtime.workers import (
    WorkerPlan,
    connect_endpoint,
    plan_workers,
    router_endpoint,
    worker_command,
)

_log = logging.getLogger("pdqik.server")

#: How often the parent looks at its children, s.
POLL_S = 0.05
#: How long a worker (and then the router) may take to stop after SIGTERM before it is killed, s.
STOP_TIMEOUT_S = 10.0


@dataclass
class Worker:
    """A running worker: its plan, its process, its command and where it writes its stats."""

    plan: WorkerPlan
    command: list[str]
    stats_path: Path
    proc: subprocess.Popen = field(init=False)

    def start(self) -> None:
        """Starts its process (stdout and stderr: the parent's)."""
        self.proc = subprocess.Popen(
            self.command,
            stdin=subprocess.DEVNULL,
            preexec_fn=die_with_parent,  # noqa: PLW1509 - one C call
        )
        pin = f"loop thread on CPU {self.plan.cpu}" if self.plan.cpu is not None else "not pinned"
        _log.info("%s: pid %d, %s: %s", self.plan.name, self.proc.pid, pin, " ".join(self.command))

    def record(self) -> tuple[dict, dict]:
        """(What the merged stats say of it: its own loop figures, its robots' figures)."""
        stats: dict = {}
        if self.stats_path.exists():
            stats = json.loads(self.stats_path.read_text(encoding="utf-8"))
        return {
            "index": self.plan.index,
            "robots": list(self.plan.robot_ids),
            "cpu": self.plan.cpu,
            "pid": self.proc.pid,
            "exit_code": self.proc.returncode,
            "command": self.command,
            "stats": {k: v for k, v in stats.items() if k != "robots"},
        }, stats.get("robots", {})


class _Signals:
    """SIGINT/SIGTERM noted, to be passed on by the supervision loop."""

    def __init__(self) -> None:
        self.received: int | None = None

    def __call__(self, signum: int, _frame: object) -> None:
        if self.received is None:
            self.received = signum

    def install(self) -> None:
        signal.signal(signal.SIGTERM, self)
        signal.signal(signal.SIGINT, self)


def run_workers(parser: argparse.ArgumentParser, args: argparse.Namespace, robots: list[RobotModel]) -> int:
    """The parent of ``pdq-server --workers``: runs the deployment until a signal or a failure.

    Args:
        parser: pdq-server's parser (the workers' command lines are written with its flags).
        args: The parsed flags (checked: workers.check_worker_flags).
        robots: The robots of ``args.robot``, in order, their ids checked to differ.

    Returns:
        EXIT_OK after a signal, EXIT_FAILURE when the router or a worker failed.
    """
    signals = _Signals()
    signals.install()
    plans = plan_workers(list(args.robot), [r.robot_id for r in robots], args.workers, args.worker_cpus)
    endpoint, start_router = router_endpoint(args)
    started = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="pdq-server-workers-") as tmp:
        folder = Path(tmp)
        router = RouterProcess(endpoint, folder / "router.log", tied=True) if start_router else None
        workers: list[Worker] = []
        try:
            if router is not None:
                router.wait_ready(ROUTER_START_TIMEOUT_S)
                _log.info("pdq-router (pid %d) routes on %s", router.proc.pid, endpoint)
            target = connect_endpoint(endpoint)
            for plan in plans:
                if signals.received is not None:  # asked to stop while starting: start no more
                    break
                stats_path = folder / f"worker-{plan.index}.json"
                workers.append(
                    Worker(plan, worker_command(parser, args, plan, target, stats_path), stats_path)
                )
                workers[-1].start()
            _log.info("%d worker(s) for %d robot(s) through %s", len(workers), len(robots), target)
            failure = _supervise(workers, router, signals)
        except RouterStartError as exc:
            failure = f"the router did not start: {exc}"
        finally:
            _stop_all(workers, router, signals.received or signal.SIGTERM)
        failure = failure or _failed_stop(workers)
        stats = _merged(workers, router, endpoint, time.monotonic() - started)
    if args.stats_json is not None:
        args.stats_json.write_text(json.dumps(stats, indent=2) + "\n", encoding="utf-8")
    if failure is not None:
        _log.error("%s; every worker is stopped", failure)
        return EXIT_FAILURE
    _log.info("stopped after %.1f s", stats["run_s"])
    return EXIT_OK


def _supervise(workers: list[Worker], router: RouterProcess | None, signals: _Signals) -> str | None:
    """Waits for a signal (None) or a child that ends unasked (what failed)."""
    while signals.received is None:
        for worker in workers:
            code = worker.proc.poll()
            if code is not None:
                return f"{worker.plan.name}, pid {worker.proc.pid}, exited with status {code}"
        if router is not None and router.proc.poll() is not None:
            return f"the router (pid {router.proc.pid}) exited with status {router.proc.returncode}"
        time.sleep(POLL_S)
    return None


def _stop_all(workers: list[Worker], router: RouterProcess | None, signum: int) -> None:
    """Passes ``signum`` to every worker at once, waits for each (killing it after
    STOP_TIMEOUT_S), then stops the router: the workers withdraw their tokens through it first."""
    for worker in workers:
        if worker.proc.poll() is None:
            worker.proc.send_signal(signum)
    deadline = time.monotonic() + STOP_TIMEOUT_S
    for worker in workers:
        try:
            worker.proc.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            _log.error("%s did not stop within %g s: killed", worker.plan.name, STOP_TIMEOUT_S)
            stop_child(worker.proc, 5.0, signal.SIGKILL)
    if router is not None:
        router.stop(STOP_TIMEOUT_S)


def _failed_stop(workers: list[Worker]) -> str | None:
    """What failed on the way out: a worker that did not exit 0 when asked to stop."""
    for worker in workers:
        if worker.proc.returncode != 0:
            return f"{worker.plan.name}, pid {worker.proc.pid}, stopped with status {worker.proc.returncode}"
    return None


def _merged(workers: list[Worker], router: RouterProcess | None, endpoint: str, run_s: float) -> dict:
    """The deployment's stats: every robot as from one server, and each worker's own figures."""
    records, robots = [], {}
    for worker in workers:
        record, own = worker.record()
        records.append(record)
        robots.update(own)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return {
        "layout": "workers",
        "run_s": run_s,
        "robots": robots,
        "workers": records,
        "router": {
            "endpoint": endpoint,
            "started_here": router is not None,
            "pid": router.proc.pid if router is not None else None,
            "exit_code": router.proc.returncode if router is not None else None,
        },
        "children_cpu_s": {"user": children.ru_utime, "system": children.ru_stime},
    }
