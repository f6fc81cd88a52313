"""omnid/protocol is pure: no bus, async, logging or clock imports; file reads only in files.py."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).parents[2] / "omnid" / "protocol"
FORBIDDEN = {"can", "zenoh", "asyncio", "logging", "time", "socket", "threading", "os"}
FILE_CALLS = {"open", "read_text", "read_bytes", "write_text", "write_bytes"}


def _imports(tree: ast.AST) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def _calls(tree: ast.AST) -> set[str]:
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            out.add(f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", ""))
    return out


def test_no_forbidden_imports() -> None:
    files = sorted(PACKAGE.glob("*.py"))
    assert len(files) >= 8
    for path in files:
        bad = _imports(ast.parse(path.read_text())) & FORBIDDEN
        assert not bad, f"{path.name} imports {bad}"


def test_file_access_only_in_files_py() -> None:
    for path in sorted(PACKAGE.glob("*.py")):
        used = _calls(ast.parse(path.read_text())) & FILE_CALLS
        if path.name == "files.py":
            assert used == {"read_text"}
        else:
            assert not used, f"{path.name} calls {used}"
