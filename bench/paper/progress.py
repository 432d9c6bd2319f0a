"""A text progress bar on stderr for long benchmarks: redrawn in place on a terminal, and a line
every few percent (or at least every 30 s) when stderr is a file or a pipe."""

from __future__ import annotations

import math
import sys
import time
from typing import TextIO

_BAR_WIDTH = 28
_LOG_EVERY_FRACTION = 0.05  # non-terminal output: one line per 5 % ...
_LOG_EVERY_S = 30.0  # ... or per 30 s, whichever comes first


def _clock(seconds: float) -> str:
    seconds = max(0, int(seconds))
    return f"{seconds // 3600:d}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


class ProgressBar:
    """Progress over a known amount of work.

    Args:
        total: Units of work in all (e.g. solver calls), > 0.
        stream: Where to draw; stderr by default.
        enabled: False draws nothing (for tests and --quiet).
    """

    def __init__(self, total: float, stream: TextIO | None = None, enabled: bool = True) -> None:
        self.total = max(float(total), 1e-9)
        self.done = 0.0
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.start = time.monotonic()
        self.label = ""
        self._last_log = (-1.0, self.start)

    def advance(self, units: float, label: str = "") -> None:
        """Adds ``units`` of finished work and redraws with ``label`` (what runs now; an empty
        label keeps the last one)."""
        self.done = min(self.total, self.done + units)
        self.label = label or self.label
        if self.enabled:
            self._draw(self.label)

    def note(self, label: str) -> None:
        """Redraws with a new label without adding work."""
        self.advance(0.0, label)

    def _line(self, label: str) -> str:
        fraction = self.done / self.total
        elapsed = time.monotonic() - self.start
        eta = elapsed * (1.0 - fraction) / fraction if fraction > 1e-6 else float("nan")
        filled = round(_BAR_WIDTH * fraction)
        eta_text = _clock(eta) if math.isfinite(eta) else "?"
        return (
            f"[{'#' * filled}{'.' * (_BAR_WIDTH - filled)}] {100 * fraction:5.1f}%  "
            f"elapsed {_clock(elapsed)}  left ~{eta_text}  {label}"
        )

    def _draw(self, label: str) -> None:
        if self.tty:
            self.stream.write("\r\x1b[2K" + self._line(label)[:200])
            self.stream.flush()
            return
        fraction, now = self.done / self.total, time.monotonic()
        last_fraction, last_time = self._last_log
        if fraction - last_fraction >= _LOG_EVERY_FRACTION or now - last_time >= _LOG_EVERY_S:
            self.stream.write(self._line(label) + "\n")
            self.stream.flush()
            self._last_log = (fraction, now)

    def close(self, message: str = "") -> None:
        """Finishes the bar (a final newline on a terminal) and prints ``message``."""
        if not self.enabled:
            return
        if self.tty:
            self.stream.write("\r\x1b[2K" + self._line("done") + "\n")
        if message:
            self.stream.write(message + "\n")
        self.stream.flush()
