"""Log lines that never hold up the thread that logs: formatted there, written by a thread of their
own, dropped and counted when a stderr nobody reads has filled the queue."""

from __future__ import annotations

import io
import logging
import subprocess
import sys
import threading

from pdqik.common.cli import configure_logging
from pdqik.common.log_writer import DroppingQueueHandler

from loopback import wait_for


class _StuckStream(io.StringIO):
    """A stream whose writes wait until ``release`` is set (a pipe that nobody reads)."""

    def __init__(self) -> None:
        super().__init__()
        self.release = threading.Event()
        self.entered = threading.Event()

    def write(self, text: str) -> int:
        self.entered.set()
        self.release.wait(30.0)
        return super().write(text)


def _record(i: int) -> logging.LogRecord:
    return logging.LogRecord("pdqik.test", logging.INFO, __file__, 1, "line %d", (i,), None)


def test_a_stream_that_is_not_read_drops_and_counts_lines_but_never_holds_up_the_caller():
    stream = _StuckStream()
    handler = DroppingQueueHandler(stream, capacity=8)
    handler.emit(_record(0))
    assert stream.entered.wait(5.0)  # the writer holds line 0, stuck in the stream's write
    emitter = threading.Thread(target=lambda: [handler.emit(_record(i)) for i in range(1, 101)])
    emitter.start()
    emitter.join(10.0)  # 100 lines while the stream takes none: the caller never waits on it
    assert not emitter.is_alive()
    assert handler.dropped == 100 - 8
    stream.release.set()
    handler.flush()
    lines = stream.getvalue().splitlines()
    assert lines[0] == "line 0" and lines[1] == "(92 log lines dropped: stderr was not read)"
    assert lines[2:] == [f"line {i}" for i in range(1, 9)]
    assert handler.stats() == {"log_lines_written": 9, "log_lines_dropped": 92}
    handler.close()


def test_closing_writes_what_is_queued_first():
    stream = io.StringIO()
    handler = DroppingQueueHandler(stream)
    for i in range(50):
        handler.emit(_record(i))
    handler.close()
    assert stream.getvalue().splitlines() == [f"line {i}" for i in range(50)]


def test_the_nonblocking_logging_of_a_program_writes_its_lines_in_the_usual_format(capsys):
    handler = configure_logging("info", "pdq-test", nonblocking=True)
    try:
        assert handler is not None
        logging.getLogger("pdqik.test").info("serving %s", "paper3")
        logging.getLogger("pdqik.test").debug("not shown")
        handler.flush()
        assert wait_for(lambda: handler.written == 1, 5.0)
    finally:
        configure_logging("info", "pdq-test")  # back to the plain handler; closes ours
        handler.close()
    err = capsys.readouterr().err
    assert err.endswith(" pdq-test INFO serving paper3\n") and "not shown" not in err


def test_a_program_that_exits_right_after_logging_still_writes_its_last_line():
    code = (
        "import logging; from pdqik.common.cli import configure_logging; "
        "configure_logging('info', 'pdq-test', nonblocking=True); "
        "[logging.getLogger('x').info('line %d', i) for i in range(200)]"
    )
    cmd = [sys.executable, "-c", code]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=60, check=False)
    lines = done.stderr.splitlines()
    assert done.returncode == 0 and len(lines) == 200 and lines[-1].endswith("INFO line 199")
