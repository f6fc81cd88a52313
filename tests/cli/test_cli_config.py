"""``omnid config show|check|example``, ``--version``, ``--help``, exit codes via ``main``."""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path

import pytest

from omnid import __version__
from omnid.cli import SUBCOMMANDS, build_parser, main
from omnid.config import load_config, schema_index
from omnid.config.render import render_example

EXAMPLE = Path(__file__).resolve().parents[2] / "systemd" / "omnid.toml.example"


def _file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "my.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_show_prints_merged_toml_with_sources(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    f = _file(tmp_path, '[bus]\nchannel = "vcan7"\n')
    monkeypatch.setenv("OMNID_DAEMON__TIME_SCALE", "0.5")
    argv = ["config", "show", "--preset", "none", "--config", str(f), "--set", "bus.args=''"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    parsed = tomllib.loads(out)  # the output is itself a valid config file
    assert parsed["bus"]["channel"] == "vcan7"
    assert parsed["daemon"]["time_scale"] == 0.5
    lines = out.splitlines()
    assert re.search(rf'^channel = "vcan7" +# file:{re.escape(str(f.resolve()))}$', out, re.M)
    assert any(re.match(r"^time_scale = 0\.5 +# env:OMNID_DAEMON__TIME_SCALE$", x) for x in lines)
    assert any(re.match(r'^args = "" +# --set$', x) for x in lines)
    assert any(re.match(r"^interface = \S+ +# default$", x) for x in lines)


def test_show_json(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("OMNID_BUS__CHANNEL", "vcan3")
    assert main(["config", "show", "--preset", "none", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["preset"] is None
    entry = data["values"]["bus.channel"]
    assert (entry["value"], entry["source"]) == ("vcan3", "env:OMNID_BUS__CHANNEL")
    assert data["values"]["daemon.time_scale"]["source"] == "default"
    assert set(data["values"]) == set(schema_index().keys)


def test_config_errors_exit_2_and_name_file_key_value(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = _file(tmp_path, "[daemon]\ntime_scale = -2\n")
    assert main(["config", "show", "--preset", "none", "--config", str(f)]) == 2
    err = capsys.readouterr().err
    assert f"{f.resolve()}: daemon.time_scale = -2.0: a finite number > 0" in err
    broken = _file(tmp_path, "[daemon]\ntime_scale = = 2\n")
    assert main(["config", "check", "--preset", "none", str(broken)]) == 2
    assert "invalid TOML" in (err := capsys.readouterr().err) and "line 2" in err
    assert str(broken) in err


def test_check_accepts_a_good_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = _file(tmp_path, '[bus]\nchannel = "vcan1"\ninterface = "virtual"\n')
    assert main(["config", "check", "--preset", "none", str(f)]) == 0
    assert capsys.readouterr().out == f"{f}: ok (2 keys set)\n"


def test_example_file_is_in_sync_with_the_schema() -> None:
    expected = render_example(schema_index())
    assert EXAMPLE.read_text(encoding="utf-8") == expected, (
        "systemd/omnid.toml.example is stale: regenerate it with "
        "`omnid config example > systemd/omnid.toml.example`"
    )


def test_example_documents_every_key_and_uncommented_it_is_the_defaults(tmp_path: Path) -> None:
    text = render_example(schema_index())
    assert tomllib.loads(text).keys() == set(schema_index().sections)  # empty tables only
    uncommented = re.sub(r"^# (\w+ = )", r"\1", text, flags=re.M)
    path = _file(tmp_path, uncommented)
    cfg = load_config(preset=None, files=[path])
    for key, info in schema_index().keys.items():
        assert cfg.source(key).startswith("file:"), f"{key} missing from the example"
        assert cfg.value(key) == info.default
        assert f"env: OMNID_{key.upper().replace('.', '__')}" in text


def test_example_command_prints_the_example(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["config", "example"]) == 0
    assert capsys.readouterr().out == render_example(schema_index())


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"omnid {__version__}"


def test_usage_errors_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 2
    assert main(["no-such-command"]) == 2
    assert main(["simulate", "--bogus"]) == 2
    assert "usage:" in capsys.readouterr().err


def test_every_subcommand_has_help_with_an_example(capsys: pytest.CaptureFixture[str]) -> None:
    parser = build_parser()
    actions = [a for a in parser._actions if a.dest == "command"]
    names = set(actions[0].choices)  # type: ignore[arg-type]
    assert set(SUBCOMMANDS) <= names
    for name in sorted(names):
        assert main([name, "--help"]) == 0
        out = capsys.readouterr().out
        assert re.search(r"^examples?:\n  omnid ", out, re.M), f"omnid {name} --help has no example"
    for action in ("show", "check", "example"):
        assert main(["config", action, "--help"]) == 0
        assert "examples:\n  " in capsys.readouterr().out


def test_paper_is_the_default_preset(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["config", "show", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["preset"] == "paper"
    assert data["values"]["friction.mu_max"] == {
        "value": 0.25,
        "source": "preset:paper",
        "unit": data["values"]["friction.mu_max"]["unit"],
    }
    assert data["values"]["robot.normal_forces_n"]["value"] == [60.43, 50.63, 55.53]
