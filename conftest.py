"""Root of the pytest run: doctests are collected from the package only, and ``tests/`` is on
the path for the helpers every layer shares (``leak_check``).

``--doctest-modules`` (pyproject.toml) would also import every module under ``tests/`` as a
doctest module, and the per-layer ``conftest.py`` files (same basename, no packages) then clash.
"""

from __future__ import annotations

import sys
from collections.abc import Generator
from pathlib import Path

import pytest
from _pytest.doctest import DoctestModule

_PACKAGE = Path(__file__).parent / "omnid"
# helpers shared by the layers' tests (tests/leak_check.py) import as top-level modules
sys.path.insert(0, str(Path(__file__).parent / "tests"))


@pytest.hookimpl(wrapper=True)
def pytest_collect_file(
    file_path: Path, parent: pytest.Collector
) -> Generator[None, list[pytest.Collector], list[pytest.Collector]]:
    """Drop doctest collectors outside ``omnid/``."""
    collected = yield
    return [
        c
        for c in collected
        if not (isinstance(c, DoctestModule) and not file_path.is_relative_to(_PACKAGE))
    ]
