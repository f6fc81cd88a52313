"""Layering (defaults < preset < files < env < --set), sources and type handling."""

from __future__ import annotations

import pytest

from omnid.config import ConfigError, load_config
from tests.config.sample_sections import ControllerB, FrictionT, WheelsT

pytestmark = pytest.mark.usefixtures("test_schema")


def test_defaults_and_their_source() -> None:
    cfg = load_config(preset=None)
    assert cfg.value("friction.mu_max") == 0.25
    assert cfg.source("friction.mu_max") == "default"
    assert cfg.build(FrictionT) == FrictionT()
    assert cfg.keys() == [
        "friction.model",
        "friction.mu_max",
        "wheels.radius_m",
        "wheels.angles_deg",
        "wheels.count",
        "controller.kp",
        "controller.timeout_s",
        "controller.enabled",
        "controller.name",
    ]


def test_each_layer_overrides_the_previous_and_is_recorded(write) -> None:  # type: ignore[no-untyped-def]
    f = write("a.toml", "[friction]\nmu_max = 0.6\n[wheels]\nradius_m = 0.05\n")
    env = {"OMNID_WHEELS__RADIUS_M": "0.06", "OMNID_CONTROLLER__KP": "2.5"}
    cfg = load_config(preset="grippy", files=[f], env=env, sets=["controller.kp=3.5"])
    assert cfg.value("friction.mu_max") == 0.6
    assert cfg.source("friction.mu_max") == f"file:{f.resolve()}"
    assert cfg.value("wheels.radius_m") == 0.06
    assert cfg.source("wheels.radius_m") == "env:OMNID_WHEELS__RADIUS_M"
    assert cfg.value("controller.kp") == 3.5
    assert cfg.source("controller.kp") == "--set"
    assert cfg.source("friction.model") == "default"


def test_preset_layer_and_its_source() -> None:
    cfg = load_config(preset="grippy")
    assert cfg.value("friction.mu_max") == 0.5
    assert cfg.source("friction.mu_max") == "preset:grippy"
    assert load_config(preset=None).value("friction.mu_max") == 0.25


def test_later_file_wins(write) -> None:  # type: ignore[no-untyped-def]
    a = write("a.toml", "[friction]\nmu_max = 0.6\nmodel = 'atan'\n")
    b = write("b.toml", "[friction]\nmu_max = 0.7\n")
    cfg = load_config(preset=None, files=[a, b])
    assert cfg.value("friction.mu_max") == 0.7
    assert cfg.source("friction.mu_max") == f"file:{b.resolve()}"
    assert cfg.value("friction.model") == "atan"
    assert cfg.source("friction.model") == f"file:{a.resolve()}"


def test_ints_become_floats_and_arrays_tuples(write) -> None:  # type: ignore[no-untyped-def]
    f = write("a.toml", "[friction]\nmu_max = 1\n[wheels]\nangles_deg = [0, 120, 240]\n")
    cfg = load_config(preset=None, files=[f])
    built = cfg.build(WheelsT)
    assert built.angles_deg == (0.0, 120.0, 240.0)
    assert all(type(a) is float for a in built.angles_deg)
    assert type(cfg.build(FrictionT).mu_max) is float
    assert hash(built) == hash(WheelsT(angles_deg=(0.0, 120.0, 240.0)))


def test_two_dataclasses_share_one_section(write) -> None:  # type: ignore[no-untyped-def]
    f = write("a.toml", "[controller]\nkp = 4.0\ntimeout_s = 0.5\n")
    cfg = load_config(preset=None, files=[f])
    assert cfg.build(ControllerB).timeout_s == 0.5
    assert cfg.value("controller.kp") == 4.0


def test_env_values_are_toml_and_strings_may_be_bare() -> None:
    env = {
        "OMNID_WHEELS__ANGLES_DEG": "[10, 130, 250]",
        "OMNID_CONTROLLER__ENABLED": "false",
        "OMNID_FRICTION__MODEL": "atan",
        "OMNID_CONTROLLER__NAME": '"quoted"',
        "OMNID_UNRELATED": "ignored",
        "HOME": "/root",
    }
    cfg = load_config(preset=None, env=env)
    assert cfg.value("wheels.angles_deg") == (10.0, 130.0, 250.0)
    assert cfg.value("controller.enabled") is False
    assert cfg.value("friction.model") == "atan"
    assert cfg.value("controller.name") == "quoted"


def test_env_is_ignored_unless_passed() -> None:
    cfg = load_config(preset=None, env=None)
    assert cfg.source("friction.mu_max") == "default"


def test_set_values_in_toml_syntax() -> None:
    sets = [
        "wheels.angles_deg=[0.0, 120.0, 240.0]",
        "controller.enabled = false",
        'friction.model="atan"',
        "controller.name=0x10",
        "wheels.count=4",
    ]
    cfg = load_config(preset=None, sets=sets)
    assert cfg.value("wheels.angles_deg") == (0.0, 120.0, 240.0)
    assert cfg.value("controller.enabled") is False
    assert cfg.value("friction.model") == "atan"
    assert cfg.value("controller.name") == "0x10"  # a string field takes non-strings literally
    assert cfg.value("wheels.count") == 4


def test_override_revalidates_and_tags_the_source() -> None:
    cfg = load_config(preset=None)
    other = cfg.override({"friction.mu_max": 0.9}, "sweep")
    assert other.value("friction.mu_max") == 0.9
    assert other.source("friction.mu_max") == "sweep"
    assert cfg.value("friction.mu_max") == 0.25
    with pytest.raises(ConfigError, match=r"sweep: friction\.mu_max = -1\.0: a finite number > 0"):
        cfg.override({"friction.mu_max": -1}, "sweep")


def test_build_of_an_unregistered_class_is_a_key_error() -> None:
    class Other:
        pass

    with pytest.raises(KeyError, match="not registered"):
        load_config(preset=None).build(Other)
