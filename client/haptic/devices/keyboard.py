"""The keyboard as a device, for people without one: in a terminal, the arrow keys move the
handle in x (right/left) and y (up/down), Page Up / Page Down (or + and -) in z, the space bar
is the clutch (each press detaches or re-engages), h re-centres, q ends the run.

The handle is a software position (one key press moves it ``step_mm``) inside a sphere; it has
no actuators, so the force is computed and reported in the live line, not felt. Tested under
tmux (tests/system/test_keyboard.py).
"""

from __future__ import annotations

import os
import select
import sys
import termios
import tty

from pdqik.client.haptic.checks import check_range
from pdqik.client.haptic.devices.model import MM_PER_M, DeviceError, DeviceInfo, DeviceState, HapticDevice
from pdqik.client.haptic.rotation import ZERO3, Vec3, add, clipped

WORKSPACE_RADIUS_M = 0.08
#: Escape sequences and keys, and the unit step each one moves (x, y, z).
MOVES: dict[bytes, Vec3] = {
    b"\x1b[C": (1.0, 0.0, 0.0),
    b"\x1b[D": (-1.0, 0.0, 0.0),
    b"\x1b[A": (0.0, 1.0, 0.0),
    b"\x1b[B": (0.0, -1.0, 0.0),
    b"\x1b[5~": (0.0, 0.0, 1.0),
    b"\x1b[6~": (0.0, 0.0, -1.0),
    b"\x1bOC": (1.0, 0.0, 0.0),  # the same arrows in the terminal's application cursor mode
    b"\x1bOD": (-1.0, 0.0, 0.0),
    b"\x1bOA": (0.0, 1.0, 0.0),
    b"\x1bOB": (0.0, -1.0, 0.0),
    b"+": (0.0, 0.0, 1.0),
    b"-": (0.0, 0.0, -1.0),
}
CLUTCH, HOME, QUIT = b" ", b"h", b"q"


class KeyboardDevice(HapticDevice):
    """Keys move a software handle; the space bar clutches.

    Args:
        step_mm: How far one key press moves the handle, mm (device frame).
        fd: The terminal's file descriptor (standard input).
    """

    info = DeviceInfo(
        name="keyboard",
        workspace_radius_m=WORKSPACE_RADIUS_M,
        buttons=1,
        clutch="toggle",
        virtual_position=True,
    )

    def __init__(self, step_mm: float = 1.0, fd: int | None = None) -> None:
        super().__init__()
        self._step_m = check_range("step_mm", step_mm, 0.01, 20.0, "mm") / MM_PER_M
        self._fd = sys.stdin.fileno() if fd is None else fd
        if not os.isatty(self._fd):
            raise DeviceError(
                "the keyboard back-end needs a terminal on standard input (run pdq-haptic in a "
                "terminal, not with its input redirected), or pick another --device"
            )
        self._saved = termios.tcgetattr(self._fd)
        tty.setcbreak(self._fd)  # keys arrive one by one, unechoed; Ctrl-C still interrupts
        self._pos: Vec3 = ZERO3
        self._pending = b""
        self.presses = 0  # keys taken, for the summary

    def read(self, t_s: float) -> DeviceState | None:
        clutch = False
        keys = self._keys()
        for i, key in enumerate(keys):
            if key in (CLUTCH, QUIT) and i > 0:
                # a press of the clutch (or quit) gets a tick of its own: the moves typed before
                # it are steered (or held) in the phase they were typed in, those after it in the next
                self._pending = b"".join(keys[i:]) + self._pending
                break
            self.presses += 1
            if key == QUIT:
                return None
            if key == CLUTCH:
                clutch = True
                self._pending = b"".join(keys[i + 1 :]) + self._pending
                break
            if key == HOME:
                self.recentre()
            elif key in MOVES:
                move = MOVES[key]
                step = (move[0] * self._step_m, move[1] * self._step_m, move[2] * self._step_m)
                self._pos = clipped(add(self._pos, step), WORKSPACE_RADIUS_M)
        return DeviceState(self._pos, buttons=(clutch,))

    def _keys(self) -> list[bytes]:
        """The keys typed since the last read (never blocks)."""
        if select.select([self._fd], [], [], 0.0)[0]:
            self._pending += os.read(self._fd, 256)
        keys = []
        data = self._pending
        while data:
            if data[:1] == b"\x1b":
                if len(data) < 3:
                    break  # an escape sequence split across reads: wait for the rest
                end = 4 if data[2:3].isdigit() else 3
                keys.append(data[:end])
                data = data[end:]
            else:
                keys.append(data[:1])
                data = data[1:]
        self._pending = data
        return keys

    def recentre(self) -> None:
        self._pos = ZERO3

    def close(self) -> None:
        termios.tcsetattr(self._fd, termios.TCSADRAIN, self._saved)
