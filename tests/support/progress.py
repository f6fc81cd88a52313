"""A long test's heartbeat on the terminal: ``progress: <test>: <phase>, <elapsed> s``.

The vcan tier's longest tests run a child pytest for minutes without a line; around such a step

    with progress.reporting(request, "child pytest of test_cia402_master.py") as report:
        ...
        report.phase = "checking the candump capture"

prints one line every ``every_s`` (30 s) to the terminal, past pytest's output capture, until
the block ends (no line for a step shorter than ``every_s``).
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from collections.abc import Callable, Iterator

import pytest

#: seconds between two progress lines
EVERY_S = 30.0


class Report:
    """What a running step is doing; ``phase`` may change while it runs."""

    def __init__(self, name: str, phase: str) -> None:
        self.name = name
        self.phase = phase
        self.start_s = time.monotonic()

    def line(self, now_s: float) -> str:
        """``progress: <name>: <phase>, <elapsed> s``."""
        return f"progress: {self.name}: {self.phase}, {now_s - self.start_s:.0f} s"


def terminal_writer(config: pytest.Config) -> Callable[[str], None]:
    """Write one line to the terminal with pytest's capture suspended around it."""
    reporter = config.pluginmanager.get_plugin("terminalreporter")
    capman = config.pluginmanager.get_plugin("capturemanager")

    def write(text: str) -> None:
        disabled = capman.global_and_fixture_disabled() if capman else contextlib.nullcontext()
        with disabled:
            if reporter is not None:
                reporter.write_line(text)
            else:
                print(text, file=sys.__stderr__, flush=True)

    return write


@contextlib.contextmanager
def reporting(
    request: pytest.FixtureRequest,
    phase: str,
    every_s: float = EVERY_S,
    write: Callable[[str], None] | None = None,
) -> Iterator[Report]:
    """Around a long step of the test of ``request``: a progress line every ``every_s``.

    ``write`` (default: the terminal, past the capture) receives each line. The printing thread
    ends before the block does, so no line leaks into the next test.
    """
    report = Report(request.node.name, phase)
    out = write if write is not None else terminal_writer(request.config)
    stop = threading.Event()

    def beat() -> None:
        while not stop.wait(every_s):
            out(report.line(time.monotonic()))

    thread = threading.Thread(target=beat, name="test-progress", daemon=True)
    thread.start()
    try:
        yield report
    finally:
        stop.set()
        thread.join()
