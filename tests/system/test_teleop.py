"""Teleoperation over the real server on loopback: a simulated hand on a simulated device runs
the wall scenario (client/haptic/scenario.py) through an injected round-trip delay, on
simulated time (the delays are exact in ticks; only the server's answers are real)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from pdqik.bench.teleop import figures, problems, run_loop
from pdqik.client.connection import ClientOptions, RobotClient
from pdqik.client.haptic.clutch import Phase
from pdqik.client.haptic.force import RENDERED_STATUSES
from pdqik.client.haptic.link import DelayLine
from pdqik.proto.pose import Pose

from server_process import ServerProcess

pytestmark = pytest.mark.system

LENGTH_MM = 165.0  # the paper robot


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with ServerProcess(tmp_path_factory.mktemp("teleop"), ["paper3.toml"]) as proc:
        yield proc


def _run(server, delay_ms: float, passivity: bool = True, stall_s=None):
    run = run_loop(server.endpoint, "paper3", LENGTH_MM, delay_ms, passivity, stall_s)
    return run, figures(run)


def test_a_lockstep_delay_line_delivers_each_answer_exactly_the_delay_later_in_ticks(server):
    period_ns, half_ticks = 1_000_000, 10  # 20 ms round trip at 1 kHz
    with RobotClient(ClientOptions("paper3", transport=server.transport())) as client:
        client.wait_for_server(60.0)
        link = DelayLine(client, 2 * half_ticks * period_ns / 1e6, lockstep=True)
        delivered = []
        for tick in range(60):  # bounded: each tick waits at most LOCKSTEP_WAIT_S
            link.send(Pose((19.8, 0.0, 148.5)), tick * period_ns)
            answer = link.newest(tick * period_ns)
            delivered.append(0 if answer is None else answer.sequence)
    # the target produced at tick j is sent at j + 10 (sequence j + 1), answered in that tick and
    # delivered at j + 20: however slowly the machine answered
    assert delivered[: 2 * half_ticks] == [0] * (2 * half_ticks)
    assert delivered[2 * half_ticks :] == [t - 2 * half_ticks + 1 for t in range(2 * half_ticks, 60)]


def test_through_a_50_ms_link_the_wall_holds_the_hand_and_no_energy_is_generated(server):
    _, fig = _run(server, 50.0)
    assert problems(fig) == [], fig  # energy >= 0, no step, no target jump, the hand settled
    assert fig["energy_min_j"] >= 0.0
    assert fig["clutch"] == {"homed": 1, "engaged": 2, "detached": 1}
    # the hand means to be 16 mm beyond the boundary; the wall holds it near it (the late
    # discovery of the wall costs the link's delay times the hand's speed, kept by passivity)
    assert 0.5 < fig["penetration_held_mm"]["mean"] < 12.0, fig
    assert fig["force_max_n"] > 1.0  # it was felt
    assert 40.0 < fig["link_round_trip_ms"] < 60.0 and fig["stale_limit_ms"] > fig["link_round_trip_ms"]


@pytest.mark.parametrize("delay_ms", [0.0, 20.0, 100.0])
def test_at_every_delay_the_observed_energy_never_goes_below_zero_and_the_force_never_steps(server, delay_ms):
    _, fig = _run(server, delay_ms)
    assert fig["energy_min_j"] >= 0.0, fig
    assert fig["steps"]["ticks"] == 0, fig
    assert fig["settle_speed_mm_s"] <= 2.0, fig


def test_without_passivity_the_same_link_gives_the_hand_energy_it_never_put_in(server):
    _, fig = _run(server, 50.0, passivity=False)
    assert fig["energy_min_j"] < -1e-6, fig  # generated (well above rounding): what the controller prevents
    assert fig["steps"]["ticks"] == 0  # the no-step guard is not the passivity controller


def test_homing_comes_first_and_a_clutch_holds_the_robot_and_re_engages_without_a_step(server):
    run, _ = _run(server, 20.0)
    tr = run.loop.trace
    phase = np.array(tr.phase)
    force = np.array(tr.force_n)
    step = np.array(tr.command_step_mm)
    assert phase[0] == Phase.HOMING and run.loop.clutch.events[0][1] == "homed"
    homed_at = int(np.argmax(phase != Phase.HOMING))
    assert int(np.argmax(phase == Phase.ENGAGED)) >= homed_at  # no engage before homing ends
    detached = np.flatnonzero(phase == Phase.DETACHED)
    detached = detached[detached > homed_at + 1]
    assert detached.size > 500  # the scripted clutch
    assert np.all(step[detached[1:]] == 0.0)  # the target held while detached
    assert np.all(force[detached] == 0.0)  # no force while detached
    engage = detached[-1] + 1
    assert phase[engage] == Phase.ENGAGED and step[engage] == 0.0  # the target did not jump
    rise = run.loop.slew.rise_per_tick_n
    assert force[engage] <= rise + 1e-9  # the force starts from zero after the engage
    assert problems(figures(run)) == []


def test_after_the_answers_stall_the_force_is_cut_and_comes_back_without_a_step(server):
    run, fig = _run(server, 20.0, stall_s=(3.4, 0.4))  # while the hand leans on the wall
    tr = run.loop.trace
    t = np.array(tr.t_s)
    force = np.array(tr.force_n)
    fresh = np.array(tr.fresh)
    stalled = (t > 3.4 + 0.3) & (t < 3.8)
    assert not fresh[stalled].any() and np.all(force[stalled] == 0.0)  # cut: no answers came
    after = (t > 3.9) & (t < 4.2)
    # felt again; the passivity controller keeps it low while the hand backs out of the wall with
    # little energy in the observer's store
    assert fresh[after].any() and force[after].max() > 0.25, _not_fresh(run, after)
    # and cut again only while the answers that came said nothing it may render: the server
    # may search for the target the hand pushed beyond the wall (SEARCHING, the robot holding), and
    # for how long depends on where the robot is, which its motion limits (per second of the
    # server's clock) make depend on the machine's speed even in lockstep
    assert _cut_only_without_renderable_answers(run, after), _not_fresh(run, after)
    assert fig["steps"]["ticks"] == 0 and fig["energy_min_j"] >= 0.0, fig


def _cut_only_without_renderable_answers(run, window) -> bool:
    """True when before every tick in ``window`` without a fresh answer, since the last answer it
    could render, a new answer came in every tick (the link delivered) and none could be rendered."""
    tr = run.loop.trace
    received = np.array(tr.received_status)
    renderable = np.isin(received, [int(s) for s in RENDERED_STATUSES])
    for i in np.flatnonzero(window & ~np.array(tr.fresh)):
        last = np.flatnonzero(renderable[: i + 1])
        if last.size == 0 or not np.all(received[last[-1] + 1 : i + 1] != 0):
            return False
    return True


def _not_fresh(run, window) -> str:
    """Why ticks in ``window`` rendered nothing: each one's status, answer age and the loop's counts."""
    tr, loop = run.loop.trace, run.loop
    bad = np.flatnonzero(window & ~np.array(tr.fresh))
    shown = range(max(0, bad[0] - 15), min(len(tr), bad[0] + 3)) if bad.size else range(0)
    rows = [
        f"t {tr.t_s[i]:.3f} s fresh {tr.fresh[i]} rendered {tr.status[i]} age {tr.answer_age_ms[i]:.1f} ms "
        f"received {tr.received_status[i]} late {tr.lateness_ns[i] / 1e6:.1f} ms"
        for i in shown
    ]
    return (
        f"{bad.size} ticks without force; stale {loop.stale}, server absent {loop.absent}, "
        f"limit {loop.freshness.describe()}, summary {run.summary}:\n" + "\n".join(rows)
    )


def test_pdq_bench_teleop_at_50_ms_reports_both_runs_and_passes_its_checks(tmp_path):
    out = tmp_path / "teleop.json"
    cmd = [sys.executable, "-m", "pdqik.bench.cli", "teleop", "--delay-ms", "50", "--json", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    on, off = json.loads(out.read_text())["runs"]
    assert (on["passivity"], off["passivity"]) == (True, False)
    keys = ("energy_min_j", "force_max_n", "force_rms_n", "penetration_max_mm", "clutch", "tracking_error_mm")
    assert all(key in on and key in off for key in keys)
    assert on["energy_min_j"] >= 0.0 and on["problems"] == []
    assert "passivity on : energy min" in done.stdout and "passivity off: energy min" in done.stdout
