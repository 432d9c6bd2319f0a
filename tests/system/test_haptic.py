"""pdq-haptic's loop against a real server on loopback."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from pdqik.client.connection import ClientOptions, RobotClient
from pdqik.client.errors import ApproachTimeoutError, ClientOptionsError
from pdqik.client.haptic.cli import main as haptic_main
from pdqik.client.haptic.devices import NullDevice, PathDevice
from pdqik.client.haptic.link import DelayLine
from pdqik.client.haptic.loop import HapticLoop, HapticSettings
from pdqik.proto.pose import Pose

from loopback import endpoint, free_port
from server_process import REPO, ServerProcess

pytestmark = pytest.mark.system

STARTUP_S = 90.0
#: The approach to the first pose, s: at the motion limits it takes about 1 s, but the server moves
#: the robot by its own clock only as far as the answers it gets allow (a loaded machine answers fewer).
APPROACH_S = 60.0


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with ServerProcess(tmp_path_factory.mktemp("haptic"), ["paper3.toml"]) as proc:
        yield proc


def lockstep_loop(client: RobotClient, device: PathDevice, seconds: float) -> HapticLoop:
    """A loop on simulated time whose every tick sees the answer to its own target: on a loaded
    machine a real-time loop skips ticks, the targets jump and the motion-limited robot lags
    them, which the spring renders as a (true) force; the slack spring is a property of reach."""
    settings = HapticSettings(seconds=seconds, line_every_s=0.0, sim_time=True)
    return HapticLoop(client, device, settings, link=DelayLine(client, 0.0, lockstep=True))


def test_two_seconds_on_the_path_back_end_account_for_every_target_and_keep_the_spring_slack(server):
    with RobotClient(ClientOptions("paper3", transport=server.transport())) as client:
        client.wait_for_server(STARTUP_S)
        device = PathDevice.paper_path("circle", 165.0, rate_hz=1000.0, speed_mm_s=10.0)
        summary = lockstep_loop(client, device, seconds=2.0).run()
    assert 0 < summary.ticks <= 2001
    assert summary.sent == summary.answered + summary.superseded + summary.lost
    assert summary.answered > 0, summary
    assert summary.force_max_n < 0.1  # the circle is reachable: the spring stays slack


def test_the_loop_first_brings_the_robot_to_the_devices_pose_with_zero_force(server):
    with RobotClient(ClientOptions("paper3", transport=server.transport())) as client:
        client.wait_for_server(STARTUP_S)
        client.approach(Pose((-40.0, 0.0, 140.0)), timeout_s=10.0)  # far from the circle's start
        device = PathDevice.paper_path("circle", 165.0, rate_hz=1000.0, speed_mm_s=10.0)
        summary = lockstep_loop(client, device, seconds=0.5).run()
    assert summary.approach_s > 0.1  # ~60 mm at the motion limits
    # the ticks start where the robot is: the spring stays slack on the reachable circle
    assert summary.force_max_n < 0.1, summary


def test_an_approach_that_times_out_is_a_named_error_and_the_device_holds_zero_force(server):
    with RobotClient(ClientOptions("paper3", transport=server.transport())) as client:
        client.wait_for_server(STARTUP_S)
        client.approach(Pose((19.8, 0.0, 148.5)), timeout_s=10.0)
        device = NullDevice(Pose((-40.0, 0.0, 140.0)))
        settings = HapticSettings(seconds=0.5, line_every_s=0.0, approach_timeout_s=0.02)
        with pytest.raises(ApproachTimeoutError, match=r"did not settle within 0.02 s"):
            HapticLoop(client, device, settings).run()
        assert device.last_force_n == (0.0, 0.0, 0.0)
    with pytest.raises(ClientOptionsError, match=r"approach_timeout_s = -1, allowed >= 0 s"):
        HapticSettings(approach_timeout_s=-1)


def test_an_unreachable_command_is_felt_as_a_pull_back_towards_the_workspace(server):
    with RobotClient(ClientOptions("paper3", transport=server.transport())) as client:
        client.wait_for_server(STARTUP_S)
        device = NullDevice(Pose((0.0, 0.0, 200.0)))  # 35 mm above the straight tip: out of reach
        # 2 s: the force ramps in over 250 ticks after the approach, however few ticks a loaded
        # machine's loop keeps per second
        loop = HapticLoop(client, device, HapticSettings(seconds=2.0, line_every_s=0.0))
        summary = loop.run()
    assert summary.force_max_n == pytest.approx(3.0)  # saturated at the default limit
    assert device.last_force_n == (0.0, 0.0, 0.0)  # zero on the way out


def test_the_force_goes_to_zero_when_the_server_disappears(tmp_path):
    proc = ServerProcess(tmp_path, ["paper3.toml"])
    try:
        with RobotClient(ClientOptions("paper3", transport=proc.transport())) as client:
            client.wait_for_server(STARTUP_S)
            device = NullDevice(Pose((0.0, 0.0, 200.0)))
            loop = HapticLoop(client, device, HapticSettings(seconds=0.3, line_every_s=0.0))
            assert loop.run().force_max_n > 0.0
            assert loop.trace.force_n[-1] > 0.0
            proc.stop()
            no_approach = HapticSettings(seconds=0.3, line_every_s=0.0, approach_timeout_s=0.0)
            tail = HapticLoop(client, device, no_approach)
            tail.run()
            assert max(tail.trace.force_n) == 0.0
            assert tail.absent + tail.stale > 0
    finally:
        proc.stop()


def test_the_command_line_runs_and_writes_its_summary(server, tmp_path, capsys):
    out = tmp_path / "haptic.json"
    argv = [
        "--connect",
        server.endpoint,
        "--mode",
        "client",
        "--seconds",
        "0.5",
        "--quiet",
        "--json",
        str(out),
    ]
    code = haptic_main([*argv, "--approach-timeout-s", f"{APPROACH_S:g}"])
    assert code == 0
    data = json.loads(out.read_text())
    assert data["sent"] == data["answered"] + data["superseded"] + data["lost"]
    assert "round trip p50" in capsys.readouterr().out


def test_the_documented_replay_file_plays_through_the_command_line(server, tmp_path):
    out = tmp_path / "replay.json"
    replay = REPO / "docs" / "examples" / "replay.csv"
    argv = ["--connect", server.endpoint, "--mode", "client", "--device", "replay", "--replay", str(replay)]
    assert haptic_main([*argv, "--quiet", "--approach-timeout-s", f"{APPROACH_S:g}", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    # it ends by itself after the file's last stamp (1 s: at most 1001 ticks at 1 kHz; fewer when
    # the machine is loaded and the loop skips ticks)
    assert 0 < data["ticks"] <= 1002
    assert data["sent"] == data["answered"] + data["superseded"] + data["lost"] and data["answered"] > 0


def test_no_server_found_is_a_runtime_failure_and_rust_log_shows_zenohs_own_lines():
    port = free_port()  # nothing listens there: a peer session opens, no server ever appears
    env = {**os.environ, "RUST_LOG": "info"}
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "pdqik.client.haptic.cli",
            "--connect",
            endpoint(port),
            "--server-timeout",
            "0.5",
        ],
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
        check=False,
    )
    assert done.returncode == 1, done.stderr
    assert "pdq-haptic ERROR no server serves robot 'paper3'" in done.stderr
    assert "zenoh::net::runtime" in done.stdout  # Zenoh's log, on stdout as Zenoh writes it


def test_a_usage_error_exits_with_code_2_and_the_usage():
    done = subprocess.run(
        [sys.executable, "-m", "pdqik.client.haptic.cli", "--device", "replay"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert done.returncode == 2 and done.stderr.startswith("usage: pdq-haptic")
    assert "--device replay needs --replay FILE" in done.stderr


def test_nothing_listening_is_a_clear_error_with_exit_code_1_not_a_traceback(capsys):
    port = free_port()
    args = ["--mode", "client", "--connect", f"tcp/127.0.0.1:{port}", "--server-timeout", "0.3", "--quiet"]
    assert haptic_main(args) == 1
    err = capsys.readouterr().err
    assert f"pdq-haptic ERROR cannot reach tcp/127.0.0.1:{port}" in err
    assert "nothing listens" in err and "Traceback" not in err


def test_a_peer_that_reaches_nothing_says_why_instead_of_no_server(capsys):
    port = free_port()
    args = ["--connect", f"tcp/127.0.0.1:{port}", "--server-timeout", "0.3", "--quiet"]
    assert haptic_main(args) == 1
    err = capsys.readouterr().err
    assert "pdq-haptic ERROR no server serves robot" in err
    assert "it reached no Zenoh router or peer: nothing listens on" in err


def _haptic(server, *flags: str, timeout_s: float = 120.0) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "pdqik.client.haptic.cli", "--mode", "client", "--connect", server.endpoint]
    return subprocess.run([*cmd, *flags], capture_output=True, text=True, timeout=timeout_s, check=False)


def test_an_approach_that_cannot_settle_names_its_cause_in_one_plain_line(tmp_path):
    # the paper's robot with a tenth of its motion limits: the approach to the circle's start takes
    # seconds, so 0.4 s cannot settle however fast or slow the machine answers (over any span the
    # motion stays within the limits times the span plus 0.1 s), and is long enough for answers
    slow = tmp_path / "paper3.toml"
    text = (REPO / "robots" / "paper3.toml").read_text()
    slow.write_text(
        text.replace("max_cable_speed_mm_s = 20.0", "max_cable_speed_mm_s = 2.0").replace(
            "max_bending_speed_rad_s = 2.0", "max_bending_speed_rad_s = 0.2"
        )
    )
    with ServerProcess(tmp_path, [str(slow)]) as server:
        done = _haptic(server, "--approach-timeout-s", "0.4", "--quiet")
    assert done.returncode == 1, done.stderr
    assert "pdq-haptic ERROR the approach of tip position (19.8, 0.0, 148.5) mm did not settle" in done.stderr
    assert ("last status LIMITED" in done.stderr and "at its motion limits: allow longer" in done.stderr) or (
        "last status SEARCHING" in done.stderr and "searching for a far solution: allow longer" in done.stderr
    ), done.stderr
    assert "Traceback" not in done.stderr and "reachable pose" not in done.stderr


def test_a_server_whose_slots_are_taken_is_reported_busy_not_absent(tmp_path):
    import threading

    with ServerProcess(tmp_path, ["paper3.toml"], "--max-clients", "1") as busy:
        stop = threading.Event()
        with RobotClient(ClientOptions("paper3", transport=busy.transport())) as other:
            other.wait_for_server(STARTUP_S)
            other.approach(Pose((19.8, 0.0, 148.5)), timeout_s=10.0)

            def steer() -> None:  # the one slot's owner keeps steering
                while not stop.wait(0.002):
                    other.send_target(Pose((19.8, 0.0, 148.5)))

            thread = threading.Thread(target=steer, daemon=True)
            thread.start()
            try:
                done = _haptic(busy, "--approach-timeout-s", "1", "--quiet")
            finally:
                stop.set()
                thread.join(5.0)
    assert done.returncode == 1, done.stderr
    assert "pdq-haptic ERROR robot 'paper3' is BUSY" in done.stderr
    assert "no server" not in done.stderr and "Traceback" not in done.stderr


def test_a_missing_vendor_package_is_one_named_line(server):
    done = _haptic(server, "--device", "forcedimension", "--quiet")
    assert done.returncode == 1, done.stderr
    assert "pdq-haptic ERROR the forcedimension back-end needs the optional package" in done.stderr
    assert "Traceback" not in done.stderr


def test_the_simulated_hand_runs_the_wall_scenario_from_the_command_line(server, tmp_path):
    out = tmp_path / "sim.json"
    done = _haptic(server, "--device", "simulated", "--delay-ms", "20", "--quiet", "--json", str(out))
    assert done.returncode == 0, done.stderr
    summary = json.loads(out.read_text())
    assert (summary["homed"], summary["engages"], summary["detaches"]) == (1, 2, 1)
    assert summary["energy_min_j"] >= 0.0 and summary["delay_ms"] == 20.0
    assert summary["penetration_max_mm"] > 0.5  # it met the wall
    assert "passivity: energy min" in done.stdout
