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


def _status(identity: ServerIdentity) -> bytes:
    from pdqik.proto.codec import encode_server_status
    from pdqik.proto.status import WireStatus
    from pdqik.proto.values import StatusExtras

    extras = StatusExtras(server_id=identity.server_id, server_start_unix_ns=identity.start_unix_ns)
    return encode_server_status(
        robot_id="arm1", server_time_ns=1, uptime_s=1.0, state=WireStatus.OK, v2=extras
    )


def test_of_two_servers_that_meet_at_run_time_the_later_one_stops(sessions):
    from pdqik.proto import encoding
    from pdqik.server.runtime.single_server import DuplicateWatch

    first_session, second_session = sessions
    keys = RobotKeys.for_robot("arm1")
    early = ServerIdentity("hostA:1:100", "hostA", 1, 100)
    late = ServerIdentity("hostB:2:200", "hostB", 2, 200)
    early_watch = DuplicateWatch(first_session, keys, early)
    late_watch = DuplicateWatch(second_session, keys, late)
    pub_early = first_session.declare_publisher(keys.status, encoding=encoding.SERVER_STATUS)
    pub_late = second_session.declare_publisher(keys.status, encoding=encoding.SERVER_STATUS)

    def report_and_check():  # both report, as at their 10 Hz status, until each saw the other
        pub_early.put(_status(early))
        pub_late.put(_status(late))
        late_watch.check()
        early_watch.check()
        return late_watch.conflict is not None and early_watch.later

    assert wait_for(report_and_check, 5.0, interval_s=0.05)
    assert "by server hostA:1:100, which started first" in late_watch.conflict
    assert "this one (hostB:2:200) stops" in late_watch.conflict
    assert early_watch.later == {"hostB:2:200"} and early_watch.conflict is None
