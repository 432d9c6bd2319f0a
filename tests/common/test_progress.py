"""Progress bars on stderr: drawn on a terminal, nothing in a file or a pipe, nothing when off."""

from __future__ import annotations

import io

from pdqik.common.progress import Progress


class Terminal(io.StringIO):
    """A stream that says it is a terminal, as a console's stderr does."""

    def isatty(self) -> bool:
        return True


def test_on_a_terminal_the_bar_shows_the_job_the_count_and_the_label():
    out = Terminal()
    with Progress(10, "pdq-bench paper", unit="solve", stream=out) as bar:
        bar.advance(4, "3 sections, circle")
        bar.note("Fig. 3 map")
        assert bar.drawn and bar.done == 4
    text = out.getvalue()
    assert "pdq-bench paper" in text and "4/10" in text and "Fig. 3 map" in text and "solve" in text


def test_in_a_file_or_a_pipe_nothing_is_written_not_even_a_carriage_return():
    out = io.StringIO()
    with Progress(10, "job", stream=out) as bar:
        bar.advance(10, "label")
        assert not bar.drawn and bar.done == 10  # counted all the same
    assert out.getvalue() == ""


def test_switched_off_nothing_is_drawn_even_on_a_terminal():
    out = Terminal()
    with Progress(10, "job", stream=out, enabled=False) as bar:
        bar.advance(3)
    assert out.getvalue() == "" and not bar.drawn


def test_a_total_learnt_later_is_shown():
    out = Terminal()
    with Progress(None, "job", stream=out) as bar:
        bar.total = 50
        bar.advance(5)
        assert bar.total == 50
    assert "5/50" in out.getvalue()
