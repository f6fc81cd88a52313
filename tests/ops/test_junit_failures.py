"""scripts/test's failure list: one line per test, saying whether it failed or errored, and when."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

#: tests that go wrong in each way pytest's junit XML distinguishes
SAMPLE_TESTS = """
import pytest

@pytest.fixture
def breaks_in_teardown():
    yield
    raise RuntimeError("teardown")

@pytest.fixture
def breaks_in_setup():
    raise RuntimeError("setup")

def test_fails_then_errors_in_teardown(breaks_in_teardown):
    assert False

def test_errors_in_setup(breaks_in_setup):
    pass

def test_passes_then_errors_in_teardown(breaks_in_teardown):
    pass

def test_passes():
    pass

class TestGroup:
    def test_fails(self):
        assert False
"""


def _junit(tmp_path: Path) -> Path:
    """A junit XML file as the fast tier writes it (xunit2), from a real pytest run."""
    tmp_path.mkdir()
    (tmp_path / "pytest.ini").write_text("[pytest]\n")
    (tmp_path / "test_sample.py").write_text(SAMPLE_TESTS)
    (tmp_path / "test_broken.py").write_text("import omnid_no_such_module\n")
    junit = tmp_path / "junit.xml"
    subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-o",
         "junit_family=xunit2", f"--junitxml={junit}", "--continue-on-collection-errors", "."],
        cwd=tmp_path, capture_output=True, check=False, timeout=120,
    )  # fmt: skip
    return junit


def _failed_tests(junit: Path, venv: Path) -> list[str]:
    """scripts/test's own ``failed_tests`` function, run by bash on ``junit``."""
    script = (ROOT / "scripts" / "test").read_text()
    function = script[
        script.index("failed_tests() {") : script.index("\n}\n", script.index("failed_tests() {"))
        + 3
    ]
    (venv / "bin").mkdir(parents=True)
    (venv / "bin" / "python").symlink_to(sys.executable)
    result = subprocess.run(
        ["bash", "-c", f'{function}\nfailed_tests "$1"', "bash", str(junit)],
        env={"VENV": str(venv), "ROOT": str(ROOT), "PATH": "/usr/bin:/bin"},
        capture_output=True, text=True, check=True, timeout=60,
    )  # fmt: skip
    return result.stdout.splitlines()


def test_each_test_is_listed_once_with_how_it_went_wrong(tmp_path: Path) -> None:
    lines = _failed_tests(_junit(tmp_path / "run"), tmp_path / "venv")
    assert lines == [
        "test_broken (collection error)",
        "test_sample::test_fails_then_errors_in_teardown (failed, error in teardown)",
        "test_sample::test_errors_in_setup (error in setup)",
        "test_sample::test_passes_then_errors_in_teardown (error in teardown)",
        "test_sample.TestGroup::test_fails (failed)",
    ]


def test_a_missing_or_unreadable_file_lists_nothing(tmp_path: Path) -> None:
    (tmp_path / "bad.xml").write_text("<testsuite")
    for junit in (tmp_path / "absent.xml", tmp_path / "bad.xml"):
        assert _failed_tests(junit, tmp_path / junit.stem) == []
