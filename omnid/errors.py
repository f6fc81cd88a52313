"""The one error root of omnid and the kinds of failure under it.

Pure module (no I/O). Every error omnid raises on purpose is an :class:`OmnidError`; the kind
(a subclass below) says what went wrong, and the command line (``omnid.cli.main``, the only
place that knows exit codes) maps the kind to an exit code: :class:`UsageError` and
:class:`ConfigurationError` exit 2, every other ``OmnidError`` exits 1. Like python-can's
``CanTimeoutError(CanError, TimeoutError)``, a concrete error also subclasses the matching
built-in (``ValueError``, ``RuntimeError``), so code catching the built-in keeps working.
"""

from __future__ import annotations


class OmnidError(Exception):
    """An error omnid raises on purpose; its message is meant for the user (no traceback)."""


class UsageError(OmnidError, ValueError):
    """The command line asks for what cannot be done: a bad option value, or a file named on
    it that is missing or not of the expected kind."""


class ConfigurationError(OmnidError, ValueError):
    """Unusable configuration: a file, preset, environment variable or ``--set`` value."""


class OperationError(OmnidError):
    """A failure while running: the bus or a service cannot start, a daemon refused or did not
    answer, an optional dependency is missing. Concrete errors add the matching built-in."""
