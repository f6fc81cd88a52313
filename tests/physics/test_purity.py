"""The pure layers import no bus, network, event loop, logging or clock (ARCHITECTURE.md)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import omnid

FORBIDDEN = {"can", "zenoh", "asyncio", "logging", "socket", "time", "threading"}
ROOT = Path(omnid.__file__).parent
PURE = [ROOT / "physics", ROOT / "protocol", ROOT / "schema.py"]


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def test_pure_modules_do_not_import_io_or_clock_modules() -> None:
    files = [f for p in PURE for f in ([p] if p.is_file() else sorted(p.rglob("*.py")))]
    assert any("kernel" in f.name for f in files)
    bad = {str(f.relative_to(ROOT)): _imports(f) & FORBIDDEN for f in files}
    assert {k: v for k, v in bad.items() if v} == {}


def test_importing_physics_loads_no_bus_network_or_event_loop() -> None:
    # numba itself loads logging/time/threading, so only what omnid could pull in is checked
    code = (
        "import sys, omnid.physics, omnid.schema\n"
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'can', 'zenoh', 'asyncio'}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
