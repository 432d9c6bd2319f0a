"""Log lines that never hold up the thread that logs them: a handler that formats each record and
hands it to a writer thread through a bounded queue.

A program's stderr may be a pipe that nobody reads (a parent that collects the output only at the
end, a terminal on hold): a write to it then blocks once the pipe's buffer (64 KiB on Linux) is
full, and a 1 kHz loop that logged a line would stop with it. With this handler the logging
thread only formats the line and puts it on the queue; when the queue is full the line is dropped
and counted, and the writer says how many were dropped before its next line. ``flush`` and
``close`` (called by logging.shutdown at exit) wait a bounded time for the queue to drain.
"""

from __future__ import annotations

import contextlib
import logging
import queue
import threading
import time
from typing import TextIO

#: Lines the queue holds at most (a few seconds of a busy program's log).
DEFAULT_CAPACITY = 1024
#: How long flush and close wait for the writer at most, s.
DRAIN_TIMEOUT_S = 2.0
_STOP = None


class DroppingQueueHandler(logging.Handler):
    """Formats records in the caller's thread and writes them to ``stream`` from a thread of its own.

    Args:
        stream: Where the lines go (e.g. sys.stderr).
        capacity: Lines waiting at most; one more is dropped and counted.

    Attributes:
        dropped: Lines dropped because the queue was full (the stream was not taking them).
        written: Lines written.
    """

    def __init__(self, stream: TextIO, capacity: int = DEFAULT_CAPACITY) -> None:
        super().__init__()
        self.stream = stream
        self._queue: queue.Queue[str | None] = queue.Queue(maxsize=capacity)
        self.dropped = self.written = 0
        self._reported = 0
        self._thread = threading.Thread(target=self._write, name="pdq-log-writer", daemon=True)
        self._thread.start()

    def emit(self, record: logging.LogRecord) -> None:
        """Queues the formatted line, or drops and counts it when the queue is full."""
        try:
            line = self.format(record)
        except Exception:
            self.handleError(record)
            return
        try:
            self._queue.put_nowait(line)
        except queue.Full:
            self.dropped += 1

    def _write(self) -> None:
        while True:
            line = self._queue.get()
            if line is _STOP:
                return
            try:
                dropped = self.dropped
                if dropped > self._reported:
                    lost = dropped - self._reported
                    self.stream.write(f"({lost} log lines dropped: stderr was not read)\n")
                    self._reported = dropped
                self.stream.write(line + "\n")
                self.stream.flush()
                self.written += 1
            except (OSError, ValueError):  # the stream is closed: nothing more can be written
                self.written += 1
            finally:
                self._queue.task_done()

    def flush(self) -> None:
        """Waits until the queued lines are written, DRAIN_TIMEOUT_S at most."""
        deadline = time.monotonic() + DRAIN_TIMEOUT_S
        while self._queue.unfinished_tasks and time.monotonic() < deadline and self._thread.is_alive():
            time.sleep(0.005)

    def close(self) -> None:
        """Writes what is queued (within DRAIN_TIMEOUT_S), then stops the writer."""
        self.flush()
        with contextlib.suppress(queue.Full):  # a writer stuck on the stream: a daemon, exit goes on
            self._queue.put(_STOP, timeout=DRAIN_TIMEOUT_S)
        self._thread.join(DRAIN_TIMEOUT_S)
        super().close()

    def stats(self) -> dict[str, int]:
        """Lines written and dropped so far."""
        return {"log_lines_written": self.written, "log_lines_dropped": self.dropped}
