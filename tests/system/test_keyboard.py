"""pdq-haptic's keyboard back-end in a real terminal: tmux runs it against a real server,
send-keys types, capture-pane reads the screen, the summary JSON tells what was steered."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from debian import ensure_program

from loopback import wait_for
from server_process import ServerProcess

pytestmark = pytest.mark.system

REPO = Path(__file__).resolve().parents[2]
START_S = 90.0


class Tmux:
    """One detached tmux session on a socket of its own (killed on close)."""

    def __init__(self, tmux: str, socket: Path, command: str) -> None:
        self.base = [tmux, "-S", str(socket)]
        self.last_screen = ""
        subprocess.run(
            [*self.base, "new-session", "-d", "-s", "kb", "-x", "220", "-y", "40", command], check=True
        )

    def keys(self, *keys: str) -> None:
        subprocess.run([*self.base, "send-keys", "-t", "kb", *keys], check=True)

    def screen(self) -> str:
        done = subprocess.run(
            [*self.base, "capture-pane", "-p", "-t", "kb"], capture_output=True, text=True, check=False
        )
        if done.stdout.strip():
            self.last_screen = done.stdout
        return done.stdout

    def _wait(self, seen, timeout_s: float) -> bool:
        """Polls the screen until ``seen(screen)`` is true or timeout_s passed."""
        return wait_for(lambda: seen(self.screen()), timeout_s, 0.05) is not None

    def state(self) -> str:
        """For a failure's message: whether the session still exists, and its screen."""
        alive = subprocess.run([*self.base, "has-session", "-t", "kb"], capture_output=True, check=False)
        screen = self.screen()
        if alive.returncode == 0:
            return f"tmux session alive; screen:\n{screen}"
        return f"tmux session gone; the last screen seen:\n{self.last_screen}"

    def wait_for(self, text: str, timeout_s: float) -> bool:
        return self._wait(lambda screen: text in screen, timeout_s)

    def wait_for_phase(self, phase: str, timeout_s: float) -> bool:
        """Waits until the live line (the screen's last line with text, in the progress bar's
        brackets on a terminal) ends in ``phase``."""

        def ends_in_phase(screen: str) -> bool:
            lines = [line for line in screen.splitlines() if line.strip()]
            return bool(lines) and lines[-1].rstrip(" ]").endswith(f"  {phase}")

        return self._wait(ends_in_phase, timeout_s)

    def close(self) -> None:
        subprocess.run([*self.base, "kill-server"], capture_output=True, check=False)


def test_arrow_keys_steer_the_robot_and_the_space_bar_clutches_under_tmux(tmp_path):
    tmux = ensure_program(("tmux",), "tmux")
    out = tmp_path / "keyboard.json"
    with ServerProcess(tmp_path, ["paper3.toml"]) as server:
        command = (
            f"cd {REPO} && {sys.executable} -m pdqik.client.haptic.cli --device keyboard --mode client "
            f"--connect {server.endpoint} --seconds 60 --server-timeout {START_S:g} "
            f"--approach-timeout-s {START_S:g} --json {out}; "  # a loaded machine approaches slowly
            "sleep 30"  # keep the pane (and what it printed) for capture-pane
        )
        session = Tmux(tmux, tmp_path / "tmux.sock", command)
        try:
            assert session.wait_for(" Hz  rt p50", START_S), session.state()  # the live line
            # keys are taken in order; each clutch press is waited for on the live line before
            # the keys meant for its phase (a loaded or pinned machine takes a while to get there)
            session.keys("Space")  # the first press engages
            assert session.wait_for_phase("engaged", START_S), session.state()
            session.keys(*["Right"] * 10)  # +10 mm
            session.keys("Space")  # detach: the robot holds
            assert session.wait_for_phase("detached", START_S), session.state()
            session.keys(*["Left"] * 5)  # the handle moves back, the target stays
            session.keys("Space")  # re-engage from here
            assert session.wait_for_phase("engaged", START_S), session.state()
            session.keys("Up", "Up", "Up")  # +3 mm in y
            session.keys("q")  # after the three: they are taken first
            assert wait_for(out.exists, 30.0, 0.1), session.state()
            summary = json.loads(out.read_text())
            screen = session.screen()
        finally:
            session.close()
    assert (summary["homed"], summary["engages"], summary["detaches"]) == (1, 2, 1), summary
    assert summary["last_target_mm"] == pytest.approx([10.0, 3.0, 148.5], abs=1e-6)
    assert "clutch: homed 1, engaged 2, detached 1" in screen
