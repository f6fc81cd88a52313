"""Planted-parameter recovery, generalisation to a held-out manoeuvre, the round trip."""

from __future__ import annotations

from pathlib import Path

import pytest

from omnid.config import load_config
from omnid.identify.report import FITTED, write_outputs
from omnid.identify.session import Identification, identify
from omnid.identify.synthetic import sine_sweep, steps
from tests.identify.logs import PLANTED, base_config, planted_config, write_log


@pytest.fixture(scope="module")
def fitted(tmp_path_factory: pytest.TempPathFactory) -> tuple[Identification, Path]:
    folder = tmp_path_factory.mktemp("identify")
    truth = planted_config()
    train = write_log(folder, "steps", steps(3.0, seed=2), truth)
    held = write_log(folder, "sweep", sine_sweep(3.0), truth)
    ident = identify(
        [train.log], base_config(), poses=[train.poses], keys=list(PLANTED), holdout=held.log
    )
    out = folder / "out"
    write_outputs(ident, out)
    return ident, out


def test_planted_parameters_are_recovered_within_their_tolerance(fitted) -> None:
    ident, _out = fitted
    outside = []
    for i, (key, (true, tol)) in enumerate(PLANTED.items()):
        value = ident.result.values[key]
        assert abs(value / true - 1) <= tol, (key, value, true)
        assert key not in ident.result.unidentifiable
        lo, hi = ident.result.interval(i)
        assert 1.002 < hi / lo < 1.5, (key, lo, hi)  # neither a point nor unbounded
        if not lo <= true <= hi:
            outside.append(key)
    # 95 % intervals: over five noise seeds 22 of 25 true values fell inside (docs/identify.md)
    assert len(outside) <= 1, outside
    assert ident.result.cost < 0.2 * ident.result.start_cost


def test_the_fit_generalises_to_a_held_out_manoeuvre(fitted) -> None:
    ident, out = fitted
    assert ident.holdout is not None
    preset = ident.error(ident.holdout, ident.base)
    fit = ident.error(ident.holdout, ident.fitted)
    assert fit <= 0.5 * preset, (fit, preset)
    assert "Held-out cost" in (out / "report.md").read_text()


def test_fitted_toml_loads_and_replays_to_the_reported_error(fitted) -> None:
    ident, out = fitted
    config = load_config(files=[out / FITTED])
    params = config.robot_params()
    assert params.motor.resistance_ohm == pytest.approx(
        tuple(ident.result.values[f"motor.resistance_ohm[{n}]"] for n in (1, 2, 3)), rel=1e-5
    )
    assert params.robot.mass_kg == pytest.approx(ident.result.values["robot.mass_kg"], rel=1e-5)
    run = ident.runs[0]
    assert ident.error(run, params) == pytest.approx(ident.result.cost, rel=1e-9)
    report = (out / "report.md").read_text()
    assert "| `robot.mass_kg` |" in report
    assert "| `motor.resistance_ohm[3]` |" in report
    assert (out / "steps-speed.png").stat().st_size > 1000


def test_a_parameter_the_log_cannot_see_is_flagged_with_a_hint(tmp_path: Path) -> None:
    written = write_log(tmp_path, "short", steps(2.0, seed=3), base_config())
    ident = identify(
        [written.log],
        base_config(),
        keys=["thermal.time_constant_s"],
        samples=2,
        starts=1,
        max_evaluations=3,
    )
    why = ident.result.unidentifiable["thermal.time_constant_s"]
    assert "record" in why
