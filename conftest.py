"""Root of the pytest run: doctests are collected from the package only.

``--doctest-modules`` (pyproject.toml) would also collect every module under ``tests/`` and
``examples/`` as a doctest module. ``tests/`` is a package tree: a test imports the helpers it
shares as ``tests.<folder>.<module>`` (``tests.support`` for the ones every folder uses).
"""

from __future__ import annotations

from collections.abc import Generator
from pathlib import Path

import pytest
from _pytest.doctest import DoctestModule

_PACKAGE = Path(__file__).parent / "omnid"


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
