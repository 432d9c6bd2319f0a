"""The one-server-per-robot check over real Zenoh sessions (the two-process test is in tests/system)."""

from __future__ import annotations

import os

import pytest
import zenoh

from pdqik.proto.keys import RobotKeys
from pdqik.server.runtime.errors import RobotAlreadyServedError
from pdqik.server.runtime.single_server import ServerIdentity, check_not_served

from loopback import wait_for


def test_an_unserved_robot_passes_the_check(sessions):
    _, second = sessions
    check_not_served(second, RobotKeys.for_robot("arm1"), timeout_s=0.5)


def test_a_held_token_refuses_naming_the_robot_even_when_its_holder_does_not_answer(sessions):
    first, second = sessions
    keys = RobotKeys.for_robot("arm1")
    seen = second.liveliness().declare_subscriber(keys.alive, zenoh.handlers.FifoChannel(4), history=True)
    token = first.liveliness().declare_token(keys.alive)
    assert wait_for(seen.try_recv, 5.0) is not None  # the token reached the second session
    try:
        with pytest.raises(
            RobotAlreadyServedError, match=r"robot 'arm1' is already served under pdq/arm1/\*"
        ):
            check_not_served(second, keys, timeout_s=0.5)
    finally:
        token.undeclare()


def test_the_identity_names_host_pid_and_start():
    me = ServerIdentity.of_this_process()
    assert me.pid == os.getpid() and me.server_id == f"{me.host}:{me.pid}:{me.start_unix_ns}"
