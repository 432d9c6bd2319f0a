"""A deployment through pdq-router: two servers for different robots behind one router, one
client session steering both, every target's fate accounted for."""

from __future__ import annotations

import math

import pytest

from pdqik.client.connection import ClientOptions, RobotClient
from pdqik.proto.pose import Pose
from pdqik.proto.router_process import RouterProcess
from pdqik.proto.transport import TransportOptions, open_from_options

from loopback import endpoint, free_port
from server_process import ANSWERS_NOT_TIMING, APPROACH_S, STARTUP_S, ServerProcess
from streaming import stream_windowed, unresolved_since

pytestmark = pytest.mark.system

TARGETS = 500  # per robot, at about 1 kHz
#: Each server busy-polls a core after a target by default; two of them beside the router and
#: this client would take both cores of the 2-vCPU machine from the router. Sleeping between
#: polls leaves the router its share. The answers are checked, not their timing.
SERVER_FLAGS = ("--busy-hold-s", "0", *ANSWERS_NOT_TIMING)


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
                c.approach(Pose(start), timeout_s=APPROACH_S)
            # 0.01 mm per tick round each robot's circle, a few targets in flight per robot: no
            # queue of the client, the router or a server can overflow, so none may be lost
            firsts = stream_windowed(
                clients,
                (
                    [Pose((r * math.cos(0.01 * k / r), r * math.sin(0.01 * k / r), z)) for r, _, z in starts]
                    for k in range(TARGETS)
                ),
            )
            for c, first in zip(clients, firsts, strict=True):
                acc = c.accounting()
                assert acc["sent"] == acc["answered"] + acc["superseded"] + acc["rejected"] + acc["lost"]
                assert acc["rejected"] == 0 and acc["answered"] > 0, acc
                # the approach before streamed open loop (what it lost is the machine's load)
                assert c.last_sequence - first + 1 == TARGETS and unresolved_since(c, first) == []
                assert c.latest_solution() is not None and c.latest_solution().client_id == c.client_id
                c.close()
