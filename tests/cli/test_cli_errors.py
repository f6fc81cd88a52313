"""Errors and exit codes: one error root, one mapping in ``omnid.cli.main``, one message format.

Every path goes through ``main([...])`` with a real command line and checks the exit code and
the exact ``omnid <subcommand>: error:`` prefix on stderr.
"""

from __future__ import annotations

import argparse
import ast
import importlib
import inspect
import pkgutil
import sys
from pathlib import Path

import pytest

import omnid
import omnid.errors
from omnid.cli import EXIT_CODES, build_parser, exit_code, exit_codes_sentence, main
from omnid.cli.options import PROG_DEST
from omnid.errors import ConfigurationError, OmnidError, OperationError, UsageError

REPO = Path(__file__).resolve().parents[2]


def _error_line(capsys: pytest.CaptureFixture[str]) -> str:
    """What main printed on stderr: one line, no traceback."""
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert err.count("\n") == 1 and err.endswith("\n"), err
    return err.rstrip("\n")


@pytest.mark.parametrize(
    ("argv", "prefix", "detail"),
    [
        # the subcommand's own --command option must not end up in the program name
        (["simulate", "--duration", "-1"], "omnid simulate: error: --duration -1.0: ", "> 0"),
        (
            ["simulate", "--command", "0,1,0.5", "--duration", "-1"],
            "omnid simulate: error: --duration -1.0: ",
            "> 0",
        ),
        (
            ["sweep", "--duration", "-1", "--set", "friction.mu_max=0.1:0.5:3"],
            "omnid sweep: error: --duration -1.0: ",
            "> 0",
        ),
        (["simulate", "--command", "2,0"], "omnid simulate: error: --command '2,0': ", "VX,VY"),
        (["simulate", "--preset", "no-such-preset"], "omnid simulate: error: ", "no-such-preset"),
        (["simulate", "--set", "friction.mu_max=-1"], "omnid simulate: error: --set: ", "mu_max"),
        (["sweep", "--set", "friction.mu_max=0.3"], "omnid sweep: error: give at least one", ""),
    ],
)
def test_offline_usage_and_configuration_errors_exit_2_with_the_subcommand_prefix(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    argv: list[str],
    prefix: str,
    detail: str,
) -> None:
    assert main([*argv, "--out", str(tmp_path / "out")]) == 2
    line = _error_line(capsys)
    assert line.startswith(prefix), line
    assert detail in line
    assert not (tmp_path / "out").exists()  # refused before any work


def test_missing_config_file_exits_2_naming_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    absent = tmp_path / "absent.toml"
    assert main(["config", "show", "--config", str(absent)]) == 2
    line = _error_line(capsys)
    assert line.startswith("omnid config show: error: "), line
    assert str(absent) in line


def test_config_check_of_an_invalid_file_exits_2_with_the_nested_subcommand_prefix(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[friction]\nmu_max = -1\n", encoding="utf-8")
    assert main(["config", "check", "--preset", "none", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("omnid config check: error: "), err
    assert "friction.mu_max = -1" in err and "Traceback" not in err


def test_plot_of_a_missing_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "missing.csv"
    assert main(["plot", str(missing)]) == 2
    line = _error_line(capsys)
    assert line.startswith(f"omnid plot: error: {missing}: cannot read"), line


def test_run_with_a_bad_bus_arg_exits_2_before_touching_a_bus(
    capsys: pytest.CaptureFixture[str],
) -> None:
    argv = ["run", "--preset", "none", "--interface", "virtual", "--bus-arg", "no-equals-sign"]
    assert main(argv) == 2
    line = _error_line(capsys)
    assert line.startswith("omnid run: error: --bus-arg = 'no-equals-sign': "), line


def test_run_with_a_missing_scenario_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    absent = tmp_path / "absent-scenario.toml"
    argv = ["run", "--preset", "none", "--interface", "virtual", "--no-telemetry"]
    assert main([*argv, "--scenario", str(absent)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("omnid run: error: "), err
    assert str(absent) in err and "Traceback" not in err


def test_control_with_an_item_without_equals_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["control", "pose", "x_m"]) == 2
    line = _error_line(capsys)
    assert line.startswith("omnid control: error: control = 'x_m': key=value"), line


def test_monitor_with_a_bad_plotjuggler_address_exits_2(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["monitor", "--plotjuggler", "no-port", "--duration", "0"]) == 2
    line = _error_line(capsys)
    assert line.startswith("omnid monitor: error: --plotjuggler 'no-port': "), line


def test_argparse_errors_carry_the_subcommand_name(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--command", "1,0,0"]) == 2  # --out missing
    assert "omnid simulate: error: the following arguments are required: --out" in (
        capsys.readouterr().err
    )


def test_unwritable_output_is_a_runtime_error_exit_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder", encoding="utf-8")
    argv = ["simulate", "--preset", "none", "--duration", "0.01", "--out", str(blocker / "sub")]
    assert main(argv) == 1
    line = _error_line(capsys)
    assert line.startswith("omnid simulate: error: "), line
    assert str(blocker) in line


def test_plot_without_matplotlib_is_a_runtime_error_exit_1(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["simulate", "--preset", "none", "--duration", "0.02", "--no-figure"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    assert main(["plot", str(tmp_path / "trace.csv")]) == 1
    line = _error_line(capsys)
    assert line.startswith("omnid plot: error: matplotlib is not installed"), line
    assert not (tmp_path / "trace.png").exists()


def test_an_unexpected_exception_shows_its_traceback_and_exits_1(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def broken(path: Path) -> str:
        raise KeyError("a bug")

    monkeypatch.setattr("omnid.cli.plot._first_column", broken)
    assert main(["plot", str(tmp_path / "any.csv")]) == 1
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "KeyError: 'a bug'" in err
    assert "omnid plot: error:" not in err


def test_ctrl_c_in_a_subcommand_exits_130(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def interrupted(path: Path) -> str:
        raise KeyboardInterrupt

    monkeypatch.setattr("omnid.cli.plot._first_column", interrupted)
    assert main(["plot", str(tmp_path / "any.csv")]) == 130
    assert capsys.readouterr().err == "omnid plot: interrupted\n"


# -- the error hierarchy --------------------------------------------------------------------


def _omnid_exceptions() -> dict[str, type[BaseException]]:
    """Every public exception class (not a warning) defined in omnid, by qualified name."""
    found: dict[str, type[BaseException]] = {}
    for info in pkgutil.walk_packages(omnid.__path__, "omnid."):
        module = importlib.import_module(info.name)
        for attr, value in vars(module).items():
            if (
                inspect.isclass(value)
                and issubclass(value, BaseException)
                and not issubclass(value, Warning)  # warnings are not failures
                and not attr.startswith("_")  # private: never leaves its module
                and value.__module__ == module.__name__
            ):
                found[f"{module.__name__}.{attr}"] = value
    return found


def test_every_exception_class_of_omnid_is_an_omnid_error() -> None:
    found = _omnid_exceptions()
    assert "omnid.config.errors.ConfigError" in found  # the walk reaches the packages
    assert "omnid.daemon.busio.BusAttachError" in found
    assert {k for k, v in found.items() if not issubclass(v, OmnidError)} == set()


@pytest.mark.parametrize(
    ("path", "code", "builtin"),
    [
        ("omnid.config.ConfigError", 2, ValueError),
        ("omnid.schema.ParameterError", 2, ValueError),
        ("omnid.protocol.roles.RoleError", 2, ValueError),
        ("omnid.telemetry.scenario.ScenarioError", 2, ValueError),
        ("omnid.trace.TraceFormatError", 2, ValueError),
        ("omnid.cli.options.UsageError", 2, ValueError),
        ("omnid.protocol.roles.ProtocolError", 1, ValueError),
        ("omnid.daemon.busio.BusAttachError", 1, RuntimeError),
        ("omnid.daemon.transport.BusAttachError", 1, RuntimeError),
        ("omnid.offline.figure.PlotUnavailable", 1, RuntimeError),
        ("omnid.telemetry.session.TelemetryConfigError", 1, ValueError),
        ("omnid.telemetry.requests.ControlError", 1, ValueError),
    ],
)
def test_each_error_maps_to_its_exit_code_and_keeps_its_builtin_base(
    path: str, code: int, builtin: type[Exception]
) -> None:
    module_name, _, name = path.rpartition(".")
    cls = getattr(importlib.import_module(module_name), name)
    assert issubclass(cls, OmnidError) and issubclass(cls, builtin)
    exc = cls.__new__(cls)
    assert exit_code(exc) == code


def test_the_service_start_error_is_a_runtime_error() -> None:
    found = _omnid_exceptions()
    (cls,) = [v for k, v in found.items() if k.endswith(".ServiceStartError")]
    assert issubclass(cls, OperationError) and issubclass(cls, RuntimeError)
    assert exit_code(cls("x")) == 1


def test_kinds_map_once() -> None:
    assert exit_code(UsageError("x")) == 2
    assert exit_code(ConfigurationError("x")) == 2
    assert exit_code(OperationError("x")) == 1
    assert exit_code(OmnidError("x")) == 1
    assert all(issubclass(kind, OmnidError) for kind, _ in EXIT_CODES)


def test_errors_module_is_pure() -> None:
    tree = ast.parse(Path(omnid.errors.__file__).read_text(encoding="utf-8"))
    imports = [n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))]
    assert [getattr(n, "module", None) for n in imports] == ["__future__"]


# -- program names and documentation --------------------------------------------------------


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    actions = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(actions[0].choices) if actions else {}


def test_every_subcommand_records_its_program_name() -> None:
    seen = []
    for name, parser in _subparsers(build_parser()).items():
        assert parser.get_default(PROG_DEST) == f"omnid {name}"
        seen.append(name)
        for action, nested in _subparsers(parser).items():
            assert nested.get_default(PROG_DEST) == f"omnid {name} {action}"
            seen.append(f"{name} {action}")
    assert {"simulate", "sweep", "run", "config check", "control"} <= set(seen)


def test_help_epilog_and_readme_state_the_exit_codes(capsys: pytest.CaptureFixture[str]) -> None:
    sentence = exit_codes_sentence()
    assert sentence == "0 ok, 1 runtime error, 2 usage or configuration error"
    assert main(["--help"]) == 0
    assert f"exit codes: {sentence}" in capsys.readouterr().out
    readme = " ".join((REPO / "README.md").read_text(encoding="utf-8").split())
    assert f"Exit codes: {sentence}." in readme
