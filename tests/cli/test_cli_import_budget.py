"""What the CLI imports: ``import omnid.cli`` and ``omnid --help`` load no heavy package, and a
command loads only what it uses (start-up time; scripts/bench_startup.py measures it)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from omnid.cli import SUBCOMMANDS, build_parser, main
from omnid.cli.commands import SUMMARIES

ROOT = Path(__file__).resolve().parents[2]
#: packages that cost tens to hundreds of ms to import, each needed by some commands only
HEAVY = ("zenoh", "cantools", "can", "matplotlib", "dask", "distributed", "numba", "foxglove")


def _loaded_after(code: str) -> set[str]:
    """The top-level packages imported in a fresh interpreter after running ``code``."""
    names = "sorted({m.partition('.')[0] for m in sys.modules})"
    probe = f"{code}\nimport json, sys\nprint(json.dumps({names}))"
    result = subprocess.run(
        [sys.executable, "-c", probe],
        cwd=ROOT, capture_output=True, text=True, check=True, timeout=120,
    )  # fmt: skip
    return set(json.loads(result.stdout.splitlines()[-1]))


def test_importing_the_cli_loads_no_heavy_package() -> None:
    assert _loaded_after("import omnid.cli") & set(HEAVY) == set()


def test_help_loads_no_heavy_package_nor_numpy() -> None:
    loaded = _loaded_after("from omnid.cli import main; assert main(['--help']) == 0")
    assert loaded & {*HEAVY, "numpy"} == set()
    assert not {f"omnid.cli.{name}" for name in SUBCOMMANDS} & loaded


def test_simulate_without_figure_or_mcap_loads_neither_bus_nor_plot_packages(
    tmp_path: Path,
) -> None:
    argv = ["simulate", "--preset", "none", "--duration", "0.01", "--no-figure", "--no-mcap"]
    code = f"from omnid.cli import main; assert main({[*argv, '--out', str(tmp_path)]!r}) == 0"
    loaded = _loaded_after(code)
    assert "numba" in loaded  # the physics runs
    assert loaded & {"zenoh", "cantools", "can", "matplotlib", "dask", "foxglove"} == set()


def test_help_lists_every_subcommand_with_the_summary_its_module_registers(
    capsys: pytest.CaptureFixture[str],
) -> None:
    full = build_parser()
    (action,) = (a for a in full._subparsers._group_actions if a.choices)  # type: ignore[union-attr]
    assert {c.dest: c.help for c in action._choices_actions} == SUMMARIES
    assert main(["--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for name, summary in SUMMARIES.items():
        assert f"{name} {summary}" in text


def test_a_subcommand_still_gets_its_own_options(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--help"]) == 0
    assert "--no-mcap" in capsys.readouterr().out
    assert main(["simulat", "--out", "x"]) == 2
    assert "invalid choice: 'simulat'" in capsys.readouterr().err
