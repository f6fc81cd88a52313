"""Packaging: a clean clone builds a wheel with the DBC, presets and console script, installs,
and runs `omnid --version` / `python -m omnid --version` from the installed copy.

Works on a clone of the committed tree (never builds inside the shared work tree), installs
with --no-deps into a fresh venv that borrows the dependencies of the running interpreter.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

import omnid

REPO = Path(__file__).resolve().parents[2]

pytestmark = [
    pytest.mark.skipif(shutil.which("git") is None, reason="git not installed"),
    pytest.mark.skipif(
        not (REPO / ".git").exists(), reason=f"{REPO} is not a git checkout to clone"
    ),
    pytest.mark.skipif(
        importlib.util.find_spec("wheel") is None,
        reason="the 'wheel' package is missing: pip install -e '.[test]'",
    ),
]


def _run(cmd: list[str], cwd: Path, env: dict[str, str] | None = None) -> str:
    result = subprocess.run(
        cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=300, check=False
    )
    assert result.returncode == 0, f"{cmd} failed:\n{result.stdout}\n{result.stderr}"
    return result.stdout + result.stderr


@pytest.fixture(scope="module")
def clone(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh clone of the committed tree: what a user gets from `git clone`."""
    target = tmp_path_factory.mktemp("clone") / "omnid"
    _run(["git", "clone", "--quiet", "--no-hardlinks", str(REPO), str(target)], cwd=REPO)
    return target


@pytest.fixture(scope="module")
def wheel(clone: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation"]
    _run([*cmd, "--quiet", "-w", str(out), str(clone)], cwd=out)
    wheels = list(out.glob("omnid-*.whl"))
    assert len(wheels) == 1, wheels
    return wheels[0]


@pytest.fixture(scope="module")
def installed(clone: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`pip install <clone>` into a new venv; returns the venv's bin directory."""
    env_dir = tmp_path_factory.mktemp("venv") / "env"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    py = env_dir / "bin" / "python"
    purelib = _run(
        [str(py), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"], cwd=env_dir
    )
    # Dependencies (numpy, numba, python-can, ...) come from the running interpreter's
    # site-packages, appended after the new venv's own, so omnid resolves to the install.
    (Path(purelib.strip()) / "_deps.pth").write_text(sysconfig.get_path("purelib") + "\n")
    cmd = [sys.executable, "-m", "pip", "--python", str(py), "install", "--quiet"]
    _run([*cmd, "--no-deps", "--no-build-isolation", str(clone)], cwd=env_dir)
    return env_dir / "bin"


def test_wheel_carries_dbc_presets_and_console_script(wheel: Path) -> None:
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
        dist_info = next(n.split("/")[0] for n in names if n.endswith(".dist-info/METADATA"))
        entry_points = zf.read(f"{dist_info}/entry_points.txt").decode()
        metadata = zf.read(f"{dist_info}/METADATA").decode()
    assert "omnid/protocol/omnid.dbc" in names
    assert "omnid/presets/paper.toml" in names
    assert "omnid/py.typed" in names
    assert "omnid/__main__.py" in names
    assert "[console_scripts]\nomnid = omnid.cli:main" in entry_points
    assert f"Version: {omnid.__version__}\n" in metadata
    assert "Provides-Extra: test" in metadata
    assert "Provides-Extra: plot" in metadata


def _clean_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "OMNID_"))}
    env.pop("VIRTUAL_ENV", None)
    return env


def test_installed_console_script_reports_version(installed: Path, tmp_path: Path) -> None:
    out = _run([str(installed / "omnid"), "--version"], cwd=tmp_path, env=_clean_env())
    assert out.strip() == f"omnid {omnid.__version__}"


def test_installed_python_dash_m_reports_version(installed: Path, tmp_path: Path) -> None:
    out = _run(
        [str(installed / "python"), "-m", "omnid", "--version"], cwd=tmp_path, env=_clean_env()
    )
    assert out.strip() == f"omnid {omnid.__version__}"


def test_installed_copy_is_not_the_work_tree_and_has_data(installed: Path, tmp_path: Path) -> None:
    code = (
        "import importlib.resources as r, omnid; "
        "print(omnid.__file__); "
        "print(r.files('omnid').joinpath('protocol/omnid.dbc').is_file()); "
        "print(sorted(p.name for p in r.files('omnid').joinpath('presets').iterdir()))"
    )
    out = _run([str(installed / "python"), "-c", code], cwd=tmp_path, env=_clean_env())
    location, has_dbc, presets = out.splitlines()
    assert str(installed.parent) in location
    assert not location.startswith(str(REPO))
    assert has_dbc == "True"
    assert "paper.toml" in presets
