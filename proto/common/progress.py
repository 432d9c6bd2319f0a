"""Progress of a long job on stderr, drawn by tqdm only when stderr is a terminal.

Redirected into a file or a pipe, nothing is drawn (a log would otherwise fill with ``\\r``
lines); the job's result says what it did. One helper, so that every program's bars look alike.
"""

from __future__ import annotations

import sys
from types import TracebackType
from typing import TextIO

from tqdm import tqdm

#: Least time between two redraws, s.
REDRAW_INTERVAL_S = 0.5
# tqdm's monitor thread would wake every 10 s inside 1 kHz loops; the bars need none of it
tqdm.monitor_interval = 0


class Progress:
    """A progress bar over ``total`` units of work (None: unknown, the count and rate are shown).

    Args:
        total: Units of work in all, or None.
        description: What the job is, shown first.
        unit: The unit's name, e.g. "solve" or "s".
        enabled: False draws nothing whatever the stream (--quiet).
        stream: Where to draw; stderr by default. Drawn only when it is a terminal.
    """

    def __init__(
        self,
        total: float | None,
        description: str = "",
        *,
        unit: str = "it",
        enabled: bool = True,
        stream: TextIO | None = None,
    ) -> None:
        self._bar: tqdm = tqdm(
            total=total,
            desc=description or None,
            unit=unit,
            file=stream or sys.stderr,
            disable=None if enabled else True,  # None: off unless the stream is a terminal
            dynamic_ncols=True,
            mininterval=REDRAW_INTERVAL_S,
            leave=True,
        )
        self._drawn = not self._bar.disable
        self._done = 0  # tqdm counts nothing while it draws nothing

    @property
    def drawn(self) -> bool:
        """True when the bar is drawn (enabled, on a terminal)."""
        return self._drawn

    @property
    def done(self) -> int:
        """Units of work finished so far."""
        return self._done

    @property
    def total(self) -> float | None:
        """Units of work in all."""
        return self._bar.total

    @total.setter
    def total(self, value: float | None) -> None:
        self._bar.total = value
        self._bar.refresh()

    def advance(self, units: int = 0, label: str = "") -> None:
        """Adds ``units`` of finished work; ``label`` (what runs now) replaces the last one."""
        self._done += units
        if label:
            self._bar.set_postfix_str(label, refresh=False)
        self._bar.update(units)

    def note(self, label: str) -> None:
        """Shows a new label without adding work."""
        self.advance(0, label)

    def close(self) -> None:
        """Finishes the bar (its last state stays on the terminal)."""
        self._bar.close()

    def __enter__(self) -> Progress:
        return self

    def __exit__(
        self, _type: type[BaseException] | None, _exc: BaseException | None, _tb: TracebackType | None
    ) -> None:
        self.close()
