"""pdq-server --workers: the flags, the groups of robots, the CPUs and each worker's command line."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from pdqik.common.config_file import parse_with_config, settable
from pdqik.server.runtime.arguments import build_parser
from pdqik.server.runtime.errors import ServerOptionsError
from pdqik.server.runtime.workers import (
    WORKER_OWN,
    WorkerPlan,
    check_worker_flags,
    connect_endpoint,
    parse_worker_cpus,
    parse_workers,
    plan_workers,
    router_endpoint,
    usable_cpus,
    worker_command,
)


def _args(*flags: str) -> argparse.Namespace:
    return build_parser().parse_args(["--robot", "a.toml", "--robot", "b.toml", "--robot", "c.toml", *flags])


def test_the_workers_flag_takes_a_count_or_auto_and_the_cpus_a_list():
    assert parse_workers("auto") == "auto" and parse_workers("0") == 0 and parse_workers("12") == 12
    for bad, message in (("x", "not a count or 'auto'"), ("-1", "outside 0..256"), ("999", "outside 0..256")):
        with pytest.raises(argparse.ArgumentTypeError, match=message):
            parse_workers(bad)
    assert parse_worker_cpus("auto") == "auto" and parse_worker_cpus("off") == "off"
    assert parse_worker_cpus("1,0,1") == (1, 0, 1)
    for bad in ("1,a", "", "-1"):
        with pytest.raises(argparse.ArgumentTypeError, match="CPU numbers"):
            parse_worker_cpus(bad)


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--workers", "4"], "--workers 4 for 3 robot"),
        (["--workers", "2", "--rerun", "save", "x.rrd"], "--rerun with --workers"),
        (["--workers", "2", "--cpu", "1"], "with --workers pass --worker-cpus"),
        (["--workers", "2", "--mode", "peer"], "--mode peer with --workers"),
        (
            ["--workers", "2", "--mode", "client", "--listen", "tcp/127.0.0.1:1"],
            "--listen with --mode client",
        ),
        (["--workers", "2", "--connect", "tcp/127.0.0.1:1"], "--connect with --workers needs --mode client"),
        (["--workers", "2", "--listen", "tcp/127.0.0.1:1", "--listen", "tcp/127.0.0.1:2"], "one --listen"),
        (["--workers", "2", "--zenoh-config", "z.json5"], "--zenoh-config with --workers"),
        (["--worker-cpus", "0"], "--worker-cpus 0 belongs to --workers"),
    ],
)
def test_flags_that_do_not_go_with_workers_are_named(flags, message):
    with pytest.raises(ServerOptionsError, match=message):
        check_worker_flags(_args(*flags))


def test_flags_that_go_with_workers_pass():
    for flags in (["--workers", "3"], ["--workers", "auto", "--worker-cpus", "off"], ["--rerun", "off"]):
        check_worker_flags(_args(*flags))
    check_worker_flags(_args("--workers", "2", "--mode", "client", "--connect", "tcp/127.0.0.1:1"))


def test_robots_are_grouped_in_order_as_evenly_as_can_be_and_cpus_given_in_turn():
    files = [Path(f"r{i}.toml") for i in range(5)]
    ids = [f"r{i}" for i in range(5)]
    plans = plan_workers(files, ids, 2, (3, 7))
    assert [p.robot_ids for p in plans] == [("r0", "r1", "r2"), ("r3", "r4")]
    assert [p.cpu for p in plans] == [3, 7] and plans[1].name == "worker 1 (r3, r4)"
    plans = plan_workers(files, ids, 5, (0, 1))
    assert [p.robot_ids for p in plans] == [(i,) for i in ids] and [p.cpu for p in plans] == [0, 1, 0, 1, 0]
    assert all(p.cpu is None for p in plan_workers(files, ids, 5, "off"))
    auto = plan_workers(files, ids, "auto", "auto")
    assert len(auto) == min(5, len(usable_cpus())) and [p.cpu for p in auto] == list(
        usable_cpus()[: len(auto)]
    )
    assert sum(len(p.robot_files) for p in auto) == 5


def test_the_router_is_started_on_listen_unless_one_is_given_and_reached_on_loopback():
    assert router_endpoint(_args("--workers", "2")) == ("tcp/127.0.0.1:7447", True)
    assert router_endpoint(_args("--workers", "2", "--listen", "tcp/0.0.0.0:8000")) == (
        "tcp/0.0.0.0:8000",
        True,
    )
    given = _args("--workers", "2", "--mode", "client", "--connect", "tcp/10.0.0.5:7447")
    assert router_endpoint(given) == ("tcp/10.0.0.5:7447", False)
    assert connect_endpoint("tcp/0.0.0.0:8000") == "tcp/127.0.0.1:8000"
    assert connect_endpoint("tcp/[::]:8000") == "tcp/[::1]:8000"
    assert connect_endpoint("tls/10.0.0.5:7447") == "tls/10.0.0.5:7447"


_PLAN = WorkerPlan(1, (Path("b.toml"),), ("b",), 1)


def _command_values(command: list[str]) -> argparse.Namespace:
    assert command[1:3] == ["-m", "pdqik.server.runtime.app"]
    return build_parser().parse_args(command[3:])


def test_a_worker_gets_every_flag_of_the_parent_but_its_own_which_come_from_its_plan():
    parser = build_parser()
    args = _args(
        "--workers", "3", "--rate", "500", "--deadline-us", "800", "--busy-hold-s", "0",
        "--idle-latency-us", "off", "--prefix", "lab", "--log-level", "debug",
        "--multicast-scouting", "--ros2-zenoh", "--ros2-namespace", "/x/{robot}", "--stats-json", "s.json",
    )  # fmt: skip
    worker = _command_values(worker_command(parser, args, _PLAN, "tcp/127.0.0.1:9", Path("w1.json")))
    for dest in settable(parser):
        if dest not in WORKER_OWN:
            assert getattr(worker, dest) == getattr(args, dest), dest
    assert worker.robot == [Path("b.toml")] and worker.workers == 0
    assert (worker.mode, worker.connect, worker.listen) == ("client", ["tcp/127.0.0.1:9"], [])
    assert worker.stats_json == Path("w1.json") and worker.cpu == [1]
    assert worker.idle_latency_us is None and worker.rate == 500.0


def test_a_config_files_settings_reach_the_workers_as_the_command_lines_do(tmp_path):
    config = tmp_path / "server.toml"
    config.write_text('robot = ["a.toml", "b.toml"]\nworkers = "auto"\nspin_us = 50.0\nmax_clients = 3\n')
    parser = build_parser()
    args = parse_with_config(parser, ["--config", str(config), "--max-clients", "4"])
    worker = _command_values(worker_command(parser, args, _PLAN, "tcp/127.0.0.1:9", Path("w.json")))
    assert (worker.spin_us, worker.max_clients, worker.config, worker.workers) == (50.0, 4, None, 0)


def test_only_the_first_worker_answers_unknown_robots_and_none_when_the_parent_is_told_not_to():
    parser = build_parser()
    first, second = (WorkerPlan(k, (Path("a.toml"),), ("a",), None) for k in (0, 1))
    for flags, expected in (
        ((), ("answer", "ignore")),
        (("--unknown-robots", "ignore"), ("ignore", "ignore")),
    ):
        args = _args("--workers", "3", *flags)
        got = tuple(
            _command_values(
                worker_command(parser, args, plan, "tcp/127.0.0.1:9", Path("w.json"))
            ).unknown_robots
            for plan in (first, second)
        )
        assert got == expected


def test_an_unpinned_worker_gets_no_cpu_flag():
    plan = WorkerPlan(0, (Path("a.toml"),), ("a",), None)
    command = worker_command(build_parser(), _args("--workers", "3"), plan, "tcp/127.0.0.1:9", Path("w.json"))
    assert not any(word.startswith("--cpu") for word in command)
