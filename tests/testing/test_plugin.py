"""The pytest plugin itself, run in an inner pytest (pytester): options, marker, teardown."""

from __future__ import annotations

import time

import can.interfaces.virtual as virtual

# pytester's in-process runs forget the modules they imported, and numpy and zenoh (native
# extensions) cannot be imported twice in one process: the outer session imports them once
import numpy  # noqa: F401
import pytest
import zenoh  # noqa: F401

import omnid.config  # noqa: F401
import omnid.daemon.core  # noqa: F401
import omnid.daemon.runner  # noqa: F401
import omnid.telemetry.service  # noqa: F401
import omnid.testing.child  # noqa: F401
import omnid.testing.inprocess  # noqa: F401
from tests.testing.hil_helpers import omnid_threads

pytest_plugins = ["pytester"]

_ARGS = ("-p", "no:cacheprovider", "--strict-markers")


@pytest.fixture(autouse=True)
def inner_ini(pytester: pytest.Pytester) -> None:
    """The inner session runs as strict as the project's: warnings are errors."""
    pytester.makeini(
        "[pytest]\nasyncio_default_fixture_loop_scope = function\nfilterwarnings = error\n"
    )


def test_command_line_options_and_marker_reach_the_factory(pytester: pytest.Pytester) -> None:
    pytester.makepyfile(
        """
        import pytest

        def test_defaults(omnid_emulator):
            opts = omnid_emulator.options()
            assert (opts.interface, opts.channel, opts.process) == ("socketcan", "vcan9", True)
            assert opts.start_timeout_s == 240.0

        @pytest.mark.omnid(preset="paper", sets=["friction.mu_max=0.2"], lockstep=False)
        def test_marker(omnid_emulator):
            opts = omnid_emulator.options(sets=["friction.mu_max=0.3"])
            assert opts.sets == ("friction.mu_max=0.2", "friction.mu_max=0.3")
            assert opts.lockstep is False and opts.interface == "socketcan"
            assert omnid_emulator.options(interface="virtual").interface == "virtual"
        """
    )
    result = pytester.runpytest(
        *_ARGS,
        "--omnid-interface",
        "socketcan",
        "--omnid-channel",
        "vcan9",
        "--omnid-process",
        "--omnid-start-timeout",
        "240",
    )
    result.assert_outcomes(passed=2)


def test_a_start_timeout_that_is_not_positive_is_a_usage_error(pytester: pytest.Pytester) -> None:
    pytester.makepyfile("def test_any(omnid_emulator):\n    omnid_emulator.options()\n")
    result = pytester.runpytest(*_ARGS, "--omnid-start-timeout", "0")
    assert result.ret != 0
    result.stderr.fnmatch_lines(["*--omnid-start-timeout must be > 0 s, not 0*"])


def test_without_options_the_emulator_is_in_process_on_a_unique_channel(
    pytester: pytest.Pytester,
) -> None:
    pytester.makepyfile(
        """
        import can

        def test_two(omnid_emulator):
            a, b = omnid_emulator(), omnid_emulator()
            assert a.channel != b.channel and a.bus_kwargs["interface"] == "virtual"
            assert a.advance(0.01) == b.advance(0.01)
            with can.Bus(**a.bus_kwargs) as bus:
                a.advance(0.001)
                assert bus.recv(0.0) is not None
        """
    )
    pytester.runpytest(*_ARGS).assert_outcomes(passed=1)


def test_the_marker_is_registered_under_strict_markers(pytester: pytest.Pytester) -> None:
    pytester.makepyfile(
        """
        import pytest

        @pytest.mark.omnid(preset="paper")
        def test_marked():
            pass
        """
    )
    result = pytester.runpytest(*_ARGS, "--markers")
    result.stdout.fnmatch_lines(["@pytest.mark.omnid(**options)*"])
    pytester.runpytest(*_ARGS).assert_outcomes(passed=1)


def test_a_failing_test_still_stops_its_emulators_in_bounded_time(
    pytester: pytest.Pytester,
) -> None:
    pytester.makepyfile(
        """
        def test_fails(omnid_emulator):
            emu = omnid_emulator()
            emu.open_bus()
            with emu.capture():
                emu.advance(0.05)
                raise AssertionError("the software under test misbehaved")

        def test_after(omnid_emulator):
            import threading
            names = [t.name for t in threading.enumerate()]
            assert not [n for n in names if n.startswith("omnid-testing-")], names
        """
    )
    before = set(virtual.channels)
    wall0 = time.monotonic()
    result = pytester.runpytest(*_ARGS)
    result.assert_outcomes(passed=1, failed=1)
    result.stdout.fnmatch_lines(["*the software under test misbehaved*"])
    assert time.monotonic() - wall0 < 20.0
    assert not {ch for ch, q in virtual.channels.items() if q and ch not in before}
    assert not omnid_threads()


def test_process_without_a_shared_bus_says_which_interface_is_needed(
    pytester: pytest.Pytester,
) -> None:
    pytester.makepyfile(
        """
        import pytest
        from omnid.testing import EmulatorError

        def test_process_on_a_usb_adapter(omnid_emulator):
            with pytest.raises(EmulatorError, match="socketcan .* or socketcand"):
                omnid_emulator(process=True, interface="pcan", channel="PCAN_USBBUS1")
        """
    )
    pytester.runpytest(*_ARGS).assert_outcomes(passed=1)


def test_plugin_import_is_cheap(pytester: pytest.Pytester) -> None:
    """Loaded into every pytest session of the venv: it must not pull in the emulator."""
    result = pytester.runpython_c(
        "import sys, omnid.testing.plugin; "
        "heavy = [m for m in ('can', 'numpy', 'zenoh', 'omnid.daemon') if m in sys.modules]; "
        "print('heavy', heavy)"
    )
    result.stdout.fnmatch_lines(["heavy []"])
