"""What became of each target a client sent: answered, superseded or rejected, in a bounded window.

The client numbers its targets 1, 2, 3, ... The fate of each is written by Zenoh's threads (a
Solution answers one target and lists the superseded ones; an ErrorReply rejects one) and read
by the application's thread, so every access takes one lock. Only the last ``window``
sequences are kept (a byte each): a fate reported for a sequence that already left the window,
for one never sent, or a second fate for the same sequence is counted apart and changes nothing,
so that ``lost = sent - answered - superseded - rejected`` is never negative.
"""

from __future__ import annotations

import threading

from pdqik.client.errors import ClientOptionsError

UNKNOWN, ANSWERED, SUPERSEDED, REJECTED = 0, 1, 2, 3
DEFAULT_WINDOW = 1 << 16


class SequenceLedger:
    """The fates of one client's targets (see the module docstring).

    Args:
        window: Sequences kept, >= 1 (a target's fate must arrive within this many sends).
    """

    def __init__(self, window: int = DEFAULT_WINDOW) -> None:
        if not isinstance(window, int) or window < 1:
            raise ClientOptionsError(f"ledger window = {window!r}, allowed an integer >= 1")
        self._window = window
        self._fate = bytearray(window)
        self._lock = threading.Lock()
        self.sent = 0
        self._counts = [0, 0, 0, 0]
        self.out_of_window = 0  # fates for sequences not (or no longer) in the window
        self.duplicates = 0  # a second fate for the same sequence

    def next_sequence(self) -> int:
        """Takes the next sequence to send (1, 2, ...) and clears its slot."""
        with self._lock:
            self.sent += 1
            self._fate[self.sent % self._window] = UNKNOWN
            return self.sent

    def mark(self, sequence: int, fate: int) -> bool:
        """Records a fate (ANSWERED, SUPERSEDED or REJECTED); True when it was the first one."""
        with self._lock:
            if not self.sent - self._window < sequence <= self.sent:
                self.out_of_window += 1
                return False
            slot = sequence % self._window
            if self._fate[slot] != UNKNOWN:
                self.duplicates += 1
                return False
            self._fate[slot] = fate
            self._counts[fate] += 1
            return True

    def mark_all(self, sequences, fate: int) -> None:
        """mark() for each sequence."""
        for q in sequences:
            self.mark(q, fate)

    def unresolved(self) -> list[int]:
        """The sequences still in the window without a fate (lost, or still in flight)."""
        with self._lock:
            first = max(1, self.sent - self._window + 1)
            fate, window = self._fate, self._window
            return [q for q in range(first, self.sent + 1) if fate[q % window] == UNKNOWN]

    def accounting(self) -> dict[str, int]:
        """sent, answered, superseded, rejected and lost (the rest, in flight included)."""
        with self._lock:
            answered, superseded, rejected = self._counts[ANSWERED : REJECTED + 1]
            return {
                "sent": self.sent,
                "answered": answered,
                "superseded": superseded,
                "rejected": rejected,
                "lost": self.sent - answered - superseded - rejected,
            }
