"""Starting emulators: options from the command line, the ``omnid`` marker and the call.

Precedence, lowest first: :class:`~omnid.testing.emulator.EmulatorOptions` defaults, the
``--omnid-*`` options, ``@pytest.mark.omnid(...)``, the factory call's keyword arguments;
``sets`` accumulate in that order (a later ``--set`` of the same key wins).
"""

from __future__ import annotations

import asyncio
import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from omnid.testing.emulator import Emulator
from omnid.testing.options import EmulatorError, EmulatorOptions

_FIELDS = {f.name for f in dataclasses.fields(EmulatorOptions)}


def merge_options(*layers: Mapping[str, Any]) -> EmulatorOptions:
    """Options from keyword layers, lowest precedence first; unknown keys are a TypeError."""
    values: dict[str, Any] = {}
    sets: list[str] = []
    for layer in layers:
        for key, value in layer.items():
            if key not in _FIELDS:
                raise TypeError(
                    f"omnid_emulator: unknown option {key!r}; one of {', '.join(sorted(_FIELDS))}"
                )
            if key == "sets":
                sets.extend([value] if isinstance(value, str) else value)
            elif value is not None or key == "channel":
                values[key] = value
    if values.get("config") is not None:
        values["config"] = Path(values["config"])
    if values.get("team") is not None:
        values["team"] = tuple(
            [values["team"]] if isinstance(values["team"], str) else values["team"]
        )
    return EmulatorOptions(**values, sets=tuple(sets))


def start_emulator(options: EmulatorOptions) -> Emulator:
    """Start an in-process or child-process emulator and return its handle."""
    if options.process:
        from omnid.testing.child import ChildProcessEmulator

        return ChildProcessEmulator(options)
    from omnid.testing.inprocess import InProcessEmulator

    return InProcessEmulator(options)


class EmulatorFactory:
    """What the ``omnid_emulator`` fixture gives: call it to start an emulator.

    Every emulator it started is closed by :meth:`close_all` (the fixture's teardown, run also
    when the test failed).
    """

    def __init__(self, *defaults: Mapping[str, Any]) -> None:
        self.defaults = defaults
        self.started: list[Emulator] = []

    def options(self, **kwargs: Any) -> EmulatorOptions:
        """The options a call with ``kwargs`` would use."""
        return merge_options(*self.defaults, kwargs)

    def __call__(self, **kwargs: Any) -> Emulator:
        """Start an emulator: ``preset``, ``profile``, ``interface``, ``channel``,
        ``lockstep``, ``sets``, ``config``, ``process``, ``bus_args``, ``robot``..."""
        emu = start_emulator(self.options(**kwargs))
        self.started.append(emu)
        return emu

    async def start_async(self, **kwargs: Any) -> Emulator:
        """The same for asyncio tests (boots in a worker thread; the loop keeps running)."""
        options = self.options(**kwargs)
        emu = await asyncio.to_thread(start_emulator, options)
        self.started.append(emu)
        return emu

    def close_all(self) -> None:
        """Close every emulator, newest first; raise the first failure after closing all."""
        errors: list[BaseException] = []
        while self.started:
            emu = self.started.pop()
            try:
                emu.close()
            except Exception as exc:
                errors.append(exc)
        if errors:
            if len(errors) == 1:
                raise errors[0]
            raise EmulatorError("; ".join(str(e) for e in errors))
