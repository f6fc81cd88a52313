"""The pytest plugin (entry point ``pytest11``: ``omnid = omnid.testing.plugin``).

Adds the ``omnid_emulator`` factory fixture, the ``omnid`` marker (per-test defaults) and the
options ``--omnid-interface``, ``--omnid-channel``, ``--omnid-process``,
``--omnid-start-timeout``. Importing it costs
only pytest: the emulator is loaded when the fixture is first used.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

import pytest

if TYPE_CHECKING:
    from omnid.testing.factory import EmulatorFactory

MARKER = (
    "omnid(**options): defaults for the omnid_emulator fixture of this test "
    "(preset=..., sets=[...], lockstep=..., process=...; see docs/testing-your-software.md)"
)


def pytest_addoption(parser: pytest.Parser) -> None:
    """The ``--omnid-*`` options: run the same tests against another bus."""
    group = parser.getgroup("omnid", "omnid emulator (omnid.testing)")
    group.addoption(
        "--omnid-interface",
        default=None,
        metavar="NAME",
        help="python-can interface of the emulators (default: virtual, in-process)",
    )
    group.addoption(
        "--omnid-channel",
        default=None,
        metavar="CHANNEL",
        help="channel of the emulators, e.g. vcan0 (default: a unique virtual channel)",
    )
    group.addoption(
        "--omnid-process",
        action="store_true",
        default=None,
        help="run each emulator as an 'omnid run' child process",
    )
    group.addoption(
        "--omnid-start-timeout",
        type=float,
        default=None,
        metavar="SECONDS",
        help="wall-time bound of an emulator's boot (default 60; raise it on a slow machine)",
    )


def pytest_configure(config: pytest.Config) -> None:
    """Register the ``omnid`` marker (the project runs with --strict-markers); check options."""
    config.addinivalue_line("markers", MARKER)
    timeout_s = config.getoption("omnid_start_timeout", None)
    if timeout_s is not None and not timeout_s > 0:
        raise pytest.UsageError(f"--omnid-start-timeout must be > 0 s, not {timeout_s:g}")


def command_line_defaults(config: pytest.Config) -> dict[str, Any]:
    """The options given on the command line, as factory keyword arguments."""
    out: dict[str, Any] = {}
    for key in ("interface", "channel", "process"):
        value = config.getoption(f"omnid_{key}")
        if value is not None:
            out[key] = value
    timeout_s = config.getoption("omnid_start_timeout")
    if timeout_s is not None:
        out["start_timeout_s"] = timeout_s
    return out


def marker_defaults(node: pytest.Item) -> dict[str, Any]:
    """The keyword arguments of the ``omnid`` markers of a test, closest last."""
    out: dict[str, Any] = {}
    for mark in reversed(list(node.iter_markers("omnid"))):
        if mark.args:
            raise pytest.UsageError(f"{node.nodeid}: @pytest.mark.omnid takes keywords only")
        for key, value in mark.kwargs.items():
            if key == "sets":
                out.setdefault("sets", []).extend([value] if isinstance(value, str) else value)
            else:
                out[key] = value
    return out


@pytest.fixture
def omnid_emulator(request: pytest.FixtureRequest) -> Iterator[EmulatorFactory]:
    """Factory: ``emu = omnid_emulator(preset="paper", lockstep=True, sets=[...])``.

    Every emulator started is stopped at teardown, also when the test failed, within a
    bounded time.
    """
    from omnid.testing.factory import EmulatorFactory

    factory = EmulatorFactory(command_line_defaults(request.config), marker_defaults(request.node))
    try:
        yield factory
    finally:
        factory.close_all()
