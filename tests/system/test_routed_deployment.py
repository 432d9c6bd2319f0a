"""A deployment through pdq-router: two servers for different robots behind one router, one
client session steering both, every target's fate accounted for."""

from __future__ import annotations

import math
import time

import pytest

from pdqik.client.connection import ClientOptions, RobotClient
from pdqik.proto.pose import Pose
from pdqik.proto.router_process import RouterProcess
from pdqik.proto.transport import TransportOptions, open_from_options

from loopback import endpoint, free_port, wait_for
from server_process import ServerProcess

pytestmark = pytest.mark.system

STARTUP_S = 90.0  # a cold solver cache compiles first
TARGETS = 500  # per robot, at 1 kHz
#: Each server busy-polls a core after a target by default; two of them beside the router and
#: this client would take both cores of the 2-vCPU machine from the router, whose queues then
#: drop. Sleeping between polls leaves the router its share.
SERVER_FLAGS = ("--busy-hold-s", "0")


def test_one_client_session_steers_two_robots_served_by_two_servers_behind_one_router(tmp_path):
    ep = endpoint(free_port())
    with (
        RouterProcess(ep, tmp_path / "router.log") as router,
        ServerProcess(tmp_path, ["paper3.toml"], *SERVER_FLAGS, router=ep),
        ServerProcess(tmp_path, ["uniform4.toml"], *SERVER_FLAGS, router=ep),
    ):
        router.wait_ready()
        session = open_from_options(TransportOptions(role="client", mode="client", connect=(ep,)))
        with session:
            clients = [RobotClient(ClientOptions(r), session=session) for r in ("paper3", "uniform4")]
            for c in clients:
                c.wait_for_server(STARTUP_S)
            infos = [c.info(timeout_s=5.0) for c in clients]
            assert [i.robot_id for i in infos] == ["paper3", "uniform4"]
            assert infos[0].server_id != infos[1].server_id  # two server processes
            starts = [(0.12 * i.total_length_mm, 0.0, 0.9 * i.total_length_mm) for i in infos]
            for c, start in zip(clients, starts, strict=True):
                c.approach(Pose(start), timeout_s=10.0)
            for k in range(TARGETS):  # 0.01 mm per tick round each robot's circle
                for c, (r, _, z) in zip(clients, starts, strict=True):
                    a = 0.01 * k / r
                    c.send_target(Pose((r * math.cos(a), r * math.sin(a), z)))
                time.sleep(0.001)
            for c in clients:
                assert wait_for(lambda c=c: c.accounting()["lost"] == 0, 3.0), c.accounting()
            for c in clients:
                acc = c.accounting()
                assert acc["sent"] == acc["answered"] + acc["superseded"] + acc["rejected"] + acc["lost"]
                assert acc["answered"] >= 0.9 * TARGETS and acc["rejected"] == 0, acc
                assert c.latest_solution() is not None and c.latest_solution().client_id == c.client_id
                c.close()
