"""The progress line appears only on a terminal."""

from __future__ import annotations

import io

from omnid.offline.progress import Progress


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_is_silent_when_not_a_terminal() -> None:
    stream = io.StringIO()
    p = Progress("sweep", 2.0, stream)
    p.update(1.0)
    p.close()
    assert stream.getvalue() == ""


def test_progress_on_a_terminal_shows_percent_and_ends_the_line() -> None:
    stream = _Tty()
    p = Progress("sweep", 2.0, stream)
    p.update(0.5)
    p.update(1.0)  # within 0.25 s of the previous draw: not redrawn
    p.close()
    text = stream.getvalue()
    assert text.startswith("\rsweep:  25.0% (0.50/2.00 s simulated, ")
    assert text.count("\r") == 1
    assert text.endswith("\n")
