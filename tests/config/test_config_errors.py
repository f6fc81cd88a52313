"""Every error path names the origin, the key, the value and what is allowed."""

from __future__ import annotations

from pathlib import Path

import pytest

from omnid.config import ConfigError, load_config

pytestmark = pytest.mark.usefixtures("test_schema")


def _error(**kwargs: object) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        load_config(**kwargs)  # type: ignore[arg-type]
    return info.value


def test_config_error_is_a_value_error() -> None:
    assert issubclass(ConfigError, ValueError)


def test_out_of_range_value_names_file_key_value_and_range(write) -> None:  # type: ignore[no-untyped-def]
    f = write("bad.toml", "[friction]\nmu_max = -0.3\n")
    err = _error(preset=None, files=[f])
    assert str(err) == f"{f.resolve()}: friction.mu_max = -0.3: a finite number > 0 and <= 5"
    assert (err.key, err.value) == ("friction.mu_max", -0.3)


def test_wrong_type_and_choices(write) -> None:  # type: ignore[no-untyped-def]
    f = write("bad.toml", "[friction]\nmu_max = 'high'\n")
    assert 'friction.mu_max = "high": a finite number > 0' in str(_error(preset=None, files=[f]))
    g = write("bad2.toml", "[friction]\nmodel = 'pacejka'\n")
    assert str(_error(preset=None, files=[g])).endswith(
        "friction.model = \"pacejka\": one of 'linear', 'atan'"
    )
    h = write("bad3.toml", "[wheels]\ncount = 2.5\n")
    assert "wheels.count = 2.5: an integer >= 1" in str(_error(preset=None, files=[h]))


def test_wrong_vector_length_and_cross_field_check(write) -> None:  # type: ignore[no-untyped-def]
    f = write("len.toml", "[wheels]\nangles_deg = [0, 120]\n")
    assert "wheels.angles_deg = [0.0, 120.0]: a list of 3 finite numbers" in str(
        _error(preset=None, files=[f])
    )
    g = write("same.toml", "[wheels]\nangles_deg = [0, 0, 240]\n")
    assert str(_error(preset=None, files=[g])) == (
        f"{g.resolve()}: wheels.angles_deg = [0.0, 0.0, 240.0]: three distinct angles"
    )


def test_nan_is_rejected(write) -> None:  # type: ignore[no-untyped-def]
    f = write("nan.toml", "[friction]\nmu_max = nan\n")
    assert "friction.mu_max = nan: a finite number" in str(_error(preset=None, files=[f]))


def test_unknown_section_and_key_suggest_the_closest(write) -> None:  # type: ignore[no-untyped-def]
    f = write("s.toml", "[frictoin]\nmu_max = 0.3\n")
    assert str(_error(preset=None, files=[f])) == (
        f"{f.resolve()}: unknown section [frictoin]; did you mean [friction]?"
    )
    g = write("k.toml", "[friction]\nmu_mx = 0.3\n")
    assert str(_error(preset=None, files=[g])) == (
        f"{g.resolve()}: unknown key friction.mu_mx; did you mean friction.mu_max?"
    )
    h = write("w.toml", "[wheels]\nmu_max = 0.3\n")
    assert "unknown key wheels.mu_max; did you mean friction.mu_max?" in str(
        _error(preset=None, files=[h])
    )
    z = write("z.toml", "[zzz]\nq = 1\n")
    assert "unknown section [zzz]; known sections: friction, wheels, controller" in str(
        _error(preset=None, files=[z])
    )


def test_top_level_value_is_not_a_section(write) -> None:  # type: ignore[no-untyped-def]
    f = write("top.toml", "friction = 3\n")
    assert "friction = 3: expected a [friction] table" in str(_error(preset=None, files=[f]))


def test_broken_toml_names_file_and_line(write) -> None:  # type: ignore[no-untyped-def]
    f = write("broken.toml", "[friction]\nmu_max = 0.3\nmodel = \n")
    message = str(_error(preset=None, files=[f]))
    assert message.startswith(f"{f.resolve()}: invalid TOML: ") or message.startswith(
        f"{f}: invalid TOML: "
    )
    assert "line 3" in message


def test_missing_file_is_named(tmp_path: Path) -> None:
    missing = tmp_path / "nope.toml"
    assert str(_error(preset=None, files=[missing])) == (
        f"{missing}: cannot read config file: No such file or directory"
    )


def test_unknown_preset_lists_the_available_ones() -> None:
    expected = "--preset 'slippery': unknown preset; available: grippy"
    assert str(_error(preset="slippery")) == expected
    assert "not a preset name" in str(_error(preset="../etc/passwd"))


def test_env_errors_name_the_variable() -> None:
    err = _error(preset=None, env={"OMNID_FRICTION__MU_MAX": "-1"})
    assert str(err) == (
        "environment OMNID_FRICTION__MU_MAX: friction.mu_max = -1.0: a finite number > 0 and <= 5"
    )
    err = _error(preset=None, env={"OMNID_FRICTION__MU_MAXX": "1"})
    assert str(err) == (
        "environment OMNID_FRICTION__MU_MAXX: unknown key friction.mu_maxx; "
        "did you mean friction.mu_max?"
    )
    err = _error(preset=None, env={"OMNID_FRICTION_MU_MAX": "0.3"})
    assert "did you mean OMNID_FRICTION__MU_MAX?" in str(err)
    err = _error(preset=None, env={"OMNID_FRICTION__MU_MAX": "abc"})
    assert str(err).startswith(
        "environment OMNID_FRICTION__MU_MAX: friction.mu_max = abc: not a TOML value"
    )
    assert str(err).endswith("allowed: a finite number > 0 and <= 5")


def test_set_errors() -> None:
    assert "expected section.key=VALUE" in str(_error(preset=None, sets=["friction.mu_max"]))
    assert "'mu_max' is not of the form section.key" in str(_error(preset=None, sets=["mu_max=1"]))
    err = _error(preset=None, sets=["friction.mu_max=0..3"])
    assert str(err).startswith("--set: friction.mu_max = 0..3: not a TOML value")
    assert str(_error(preset=None, sets=["friction.mu_max=9"])) == (
        "--set: friction.mu_max = 9.0: a finite number > 0 and <= 5"
    )
    assert "unknown section [whels]; did you mean [wheels]?" in str(
        _error(preset=None, sets=["whels.radius_m=1"])
    )
    # a newline cannot smuggle a second key in
    assert "not a TOML value" in str(_error(preset=None, sets=["friction.mu_max=1\nq = 2"]))
