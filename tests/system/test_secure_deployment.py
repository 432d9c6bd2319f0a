"""The README's secure deployment, as shipped in docs/secure: pdq-router over mutual TLS with
user/password and access rules, pdq-server and an operator through it; an intruder who has a
certificate and a password but no policy gets nothing and moves nothing; sessions without a
client certificate, with a wrong password or another CA are refused with their cause; the
whole deployment run by a user who is not root, from a folder of the README's making."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import pytest
import zenoh

from pdqik.client.connection import ClientOptions, RobotClient
from pdqik.client.errors import RequestTimeoutError, ServerAbsentError
from pdqik.client.haptic.cli import main as haptic_main
from pdqik.client.loadtest.cli import main as loadtest_main
from pdqik.proto.pose import Pose
from pdqik.proto.router_process import RouterProcess
from pdqik.proto.transport import (
    SessionRefusedError,
    TlsHandshakeError,
    TransportOptions,
    open_from_options,
)

from certs import make_certs
from loopback import free_port, wait_for
from server_process import ANSWERS_NOT_TIMING, APPROACH_S, REPO, ServerProcess
from streaming import stream_windowed

pytestmark = pytest.mark.system

SECURE = REPO / "docs" / "secure"
STARTUP_S = 90.0
#: A one-shot solve is searched a few starts per tick: a bound far beyond its ticks, s.
SOLVE_TIMEOUT_S = 30.0
START = Pose((19.8, 0.0, 148.5))


class Deployment:
    """docs/secure's files copied as they are into ``root`` (their paths are relative to their
    folder) with the certificates in ``root/certs``, plus an intruder: a user with a password and
    a certificate of the CA, whom no policy names."""

    server: ServerProcess

    def __init__(self, root: Path) -> None:
        self.root = root
        make_certs(root / "certs", "router", "pdq-server", "operator", "intruder")
        for name in ("router", "server", "operator"):
            self._copy(f"{name}.json5")
        self._copy("passwords.txt")
        with open(root / "passwords.txt", "a", encoding="utf-8") as f:
            f.write("intruder:intruder-password\n")
        text = (root / "operator.json5").read_text(encoding="utf-8")
        text = text.replace("certs/operator.", "certs/intruder.")
        text = text.replace('user: "operator"', 'user: "intruder"')
        (root / "intruder.json5").write_text(
            text.replace("operator-password-change-me", "intruder-password"), encoding="utf-8"
        )
        self.port = free_port()

    def _copy(self, name: str) -> None:
        shutil.copyfile(SECURE / name, self.root / name)

    def endpoint(self, host: str = "127.0.0.1") -> str:
        """The router's TLS endpoint."""
        return f"tls/{host}:{self.port}"

    def transport(self, who: str, host: str = "127.0.0.1") -> TransportOptions:
        """Client-mode options with ``who``'s configuration file."""
        config = self.root / f"{who}.json5"
        return TransportOptions(role="client", config_file=config, connect=(self.endpoint(host),))

    def variant(self, name: str, old: str, new: str) -> Path:
        """The operator's file with ``old`` replaced by ``new``, as ``name``.json5."""
        path = self.root / f"{name}.json5"
        path.write_text((self.root / "operator.json5").read_text(encoding="utf-8").replace(old, new))
        return path


@pytest.fixture(scope="module")
def deployment(tmp_path_factory):
    d = Deployment(tmp_path_factory.mktemp("secure"))
    router = RouterProcess(d.endpoint(), d.root / "router.log", d.root / "router.json5")
    try:
        router.wait_ready()
        extra = ("--zenoh-config", str(d.root / "server.json5"), *ANSWERS_NOT_TIMING)
        with ServerProcess(d.root, ["paper3.toml"], *extra, router=d.endpoint()) as server:
            d.server = server
            yield d
    finally:
        router.stop()


@pytest.fixture
def operator(deployment):
    with RobotClient(ClientOptions("paper3", transport=deployment.transport("operator"))) as c:
        c.wait_for_server(STARTUP_S)
        yield c


def test_an_operator_streams_and_queries_over_mutual_tls_with_its_password(operator, deployment):
    assert operator.info().robot_id == "paper3"
    assert operator.solve(Pose((5.0, 5.0, 160.0)), timeout_s=SOLVE_TIMEOUT_S).position_error_mm < 1e-3
    operator.approach(START, timeout_s=APPROACH_S)
    # a few in flight at a time: every target gets its fate through the TLS router on any machine
    stream_windowed([operator], ([Pose((19.8, 0.001 * k, 148.5))] for k in range(200)))
    assert wait_for(operator.latest_status, 2.0)
    by_name = ClientOptions("paper3", transport=deployment.transport("operator", "localhost"))
    with RobotClient(by_name) as by_name:
        by_name.wait_for_server(10.0)  # the router's certificate names localhost too
        assert by_name.info().robot_id == "paper3"


def _counters(operator: RobotClient) -> tuple[int, ...]:
    """The server's counters from its newest status, one report after the call."""
    seen = operator.latest_status()
    assert wait_for(lambda: operator.latest_status() is not seen, 2.0)
    s = operator.latest_status()
    return (s.received, s.answered, s.superseded, s.rejected, s.too_large, s.busy, s.queries)


def test_an_intruder_gets_no_status_info_or_solve_and_the_server_acts_on_none_of_its_targets(
    operator, deployment
):
    before = _counters(operator)
    answers_to_others = operator.inbox.counts["others"]
    transport = deployment.transport("intruder")
    with open_from_options(transport) as session:
        intruder = RobotClient(ClientOptions("paper3", transport=transport), session=session)
        with pytest.raises(ServerAbsentError, match=r"access rules let user 'intruder' see it"):
            intruder.wait_for_server(1.0)
        with pytest.raises(RequestTimeoutError):
            intruder.info(timeout_s=0.5)
        with pytest.raises(RequestTimeoutError):
            intruder.solve(START, timeout_s=0.5)
        for k in range(300):  # valid targets, and bytes that would be answered with an error
            intruder.send_target(Pose((19.8, 0.01 * k, 148.5)))
            session.put("pdq/paper3/target", b"\xff" * 16)
            time.sleep(0.001)
        time.sleep(0.5)
        assert intruder.latest_status() is None and intruder.latest_solution() is None
        assert intruder.inbox.counts["errors"] == 0 and intruder.accounting()["answered"] == 0
        intruder.close()
    assert _counters(operator) == before  # the server received none of them
    assert operator.inbox.counts["others"] == answers_to_others  # no answer to anyone else went out


def test_an_intruder_can_neither_pose_as_a_server_nor_listen_to_the_stream(operator, deployment):
    with open_from_options(deployment.transport("intruder")) as session:
        token = session.liveliness().declare_token("pdq/ghost/alive")
        fake = session.declare_queryable("pdq/ghost/info", lambda q: q.reply(q.key_expr, b"fake"))
        fake_solve = session.declare_queryable("pdq/paper3/solve", lambda q: q.reply(q.key_expr, b"fake"))
        sniffer = session.declare_subscriber("pdq/paper3/target", zenoh.handlers.FifoChannel(4096))
        answers = session.declare_subscriber("pdq/paper3/solution", zenoh.handlers.FifoChannel(4096))
        time.sleep(0.5)
        with RobotClient(ClientOptions("ghost", transport=deployment.transport("operator"))) as ghost:
            with pytest.raises(ServerAbsentError, match=r"no server serves robot 'ghost'"):
                ghost.wait_for_server(1.0)  # the intruder's token never reaches the operator
            with pytest.raises(RequestTimeoutError):
                ghost.info(timeout_s=0.5)  # nor its queryable
        assert (
            operator.solve(START, timeout_s=SOLVE_TIMEOUT_S).client_id == operator.client_id
        )  # the server's
        operator.approach(START, timeout_s=APPROACH_S)
        for _ in range(100):
            operator.send_target(START)
            time.sleep(0.001)
        time.sleep(0.3)
        assert sniffer.try_recv() is None and answers.try_recv() is None
        for entity in (token, fake, fake_solve, sniffer, answers):
            entity.undeclare()


def test_sessions_without_a_client_certificate_with_another_ca_or_a_wrong_password_are_refused(deployment):
    no_cert = deployment.variant("no-cert", "enable_mtls: true", "enable_mtls: false")
    other = make_certs(deployment.root / "other-ca", "operator")
    other_ca = deployment.variant("other-ca", '"certs/ca.pem"', f'"{other}/ca.pem"')
    wrong = deployment.variant("wrong-password", "operator-password-change-me", "guess")
    cases = [
        (no_cert, TlsHandshakeError, r"requires a client certificate \(mutual TLS\)"),
        (other_ca, TlsHandshakeError, r"not signed by the CA in .*other-ca/ca.pem \(unknown CA\)"),
        (wrong, SessionRefusedError, r"user/password of user 'operator' was not accepted"),
    ]
    for path, error, match in cases:
        options = TransportOptions(role="client", config_file=path, connect=(deployment.endpoint(),))
        with pytest.raises(error, match=match):
            open_from_options(options, timeout_s=5.0)


def test_pdq_haptic_and_pdq_loadtest_take_the_tls_endpoint_and_the_operators_file(deployment, tmp_path):
    config = str(deployment.root / "operator.json5")
    haptic = ["--zenoh-config", config, "--connect", deployment.endpoint("localhost"), "--seconds", "0.5"]
    assert haptic_main([*haptic, "--quiet", "--approach-timeout-s", f"{APPROACH_S:g}"]) == 0
    out = tmp_path / "load.json"
    load = ["--connect", deployment.endpoint(), "--zenoh-config", config, "--robot-ids", "paper3"]
    assert loadtest_main([*load, "--seconds", "1", "--rate", "200", "--json", str(out)]) == 0
    assert out.exists()
