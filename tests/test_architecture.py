"""docs/ARCHITECTURE.md against the tree: its package table names every package of omnid and
every test folder, its "Sections:" line lists the registered config sections, and tests/ is a
package tree that puts nothing on ``sys.path``. The pure layers' import rules are checked by
tests/physics/test_purity.py and tests/protocol/test_purity.py."""

from __future__ import annotations

import ast
import re
from pathlib import Path

from omnid.registry import SECTIONS

ROOT = Path(__file__).resolve().parents[1]
DOC = (ROOT / "docs" / "ARCHITECTURE.md").read_text(encoding="utf-8")
TESTS = ROOT / "tests"


def _table_rows() -> list[tuple[str, set[str]]]:
    """The package table's rows: the first cell's path and every backticked word of the row."""
    section = DOC.split("## Package layout", 1)[1].split("\n## ", 1)[0]
    rows = []
    for line in section.splitlines():
        cells = line.split("|")
        if len(cells) > 2 and cells[1].strip().startswith("`"):
            rows.append((cells[1].strip().strip("`"), set(re.findall(r"`([^`]+)`", line))))
    return rows


def _test_folders() -> list[Path]:
    """Every folder under tests/ holding Python files."""
    folders = (d for d in TESTS.rglob("*") if d.is_dir() and d.name != "__pycache__")
    return sorted(d for d in folders if any(d.glob("*.py")))


def test_the_package_table_names_every_package_of_omnid() -> None:
    named = {path for path, _ in _table_rows()}
    packages = {
        f"{p.parent.relative_to(ROOT).as_posix()}/" for p in (ROOT / "omnid").rglob("__init__.py")
    } - {"omnid/"}
    assert len(packages) >= 12
    assert sorted(packages - named) == []


def test_every_path_in_the_package_table_exists() -> None:
    paths = [path for path, _ in _table_rows() if not path.startswith("tests/<")]
    assert "omnid/physics/" in paths
    assert [p for p in paths if not any(ROOT.glob(p.rstrip("/")))] == []


def test_the_package_table_names_every_test_folder() -> None:
    tests_rows = [words for path, words in _table_rows() if path.startswith("tests/")]
    words = set().union(*tests_rows)
    folders = [d.relative_to(TESTS).as_posix() for d in _test_folders()]
    assert {"physics", "team", "support"} <= set(folders)
    assert [f for f in folders if f not in words and f"tests/{f}/" not in words] == []


def test_every_test_folder_is_a_package() -> None:
    folders = [TESTS, *_test_folders()]
    missing = [d.relative_to(ROOT).as_posix() for d in folders if not (d / "__init__.py").is_file()]
    assert missing == []


def _path_edits(path: Path) -> list[int]:
    """Lines of ``path`` that call a method of ``sys.path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    return [
        node.lineno
        for node in ast.walk(tree)
        if isinstance(node, ast.Call)
        and isinstance(node.func, ast.Attribute)
        and isinstance(target := node.func.value, ast.Attribute)
        and target.attr == "path"
        and isinstance(target.value, ast.Name)
        and target.value.id == "sys"
    ]


def test_no_test_module_edits_sys_path() -> None:
    files = [ROOT / "conftest.py", *sorted(TESTS.rglob("*.py"))]
    assert len(files) > 100
    edits = {str(f.relative_to(ROOT)): lines for f in files if (lines := _path_edits(f))}
    assert edits == {}


def test_the_sections_line_lists_every_registered_section() -> None:
    match = re.search(r"^- Sections: (.*?)(?=^- |\n\n)", DOC, re.S | re.M)
    assert match is not None
    quoted = " ".join(re.findall(r"`([^`]+)`", match[1])).split()
    listed = {word for word in quoted if re.fullmatch(r"[a-z][a-z0-9_]*", word)}
    assert listed == {name for name, _ in SECTIONS}
