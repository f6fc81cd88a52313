"""Fixtures installing the sample sections and a preset folder."""

from __future__ import annotations

from pathlib import Path

import pytest

from omnid import registry
from omnid.config import loader
from tests.config.sample_sections import TEST_SECTIONS


@pytest.fixture
def test_schema(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Path:
    """Install TEST_SECTIONS and a preset folder holding ``grippy.toml``; returns that folder."""
    monkeypatch.setattr(registry, "config_sections", lambda: tuple(TEST_SECTIONS))
    presets = tmp_path / "presets"
    presets.mkdir()
    (presets / "grippy.toml").write_text("[friction]\nmu_max = 0.5\n", encoding="utf-8")
    monkeypatch.setattr(loader, "PRESET_DIR", presets)
    return presets


@pytest.fixture
def write(tmp_path: Path):  # type: ignore[no-untyped-def]
    """Write a TOML file under tmp_path and return its path."""

    def _write(name: str, text: str) -> Path:
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        return path

    return _write
