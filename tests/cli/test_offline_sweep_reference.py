"""sweep.csv rows byte for byte against stored references, and in-kernel metrics = numpy's."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from omnid.cli import main
from omnid.offline.metrics import METRIC_COLUMNS, BodyCommand, MetricsAccumulator
from omnid.offline.run import plan_sampling, run_batch, run_metrics
from omnid.physics import RobotParams

DATA = Path(__file__).parent / "data"

#: stored name -> (command, varied items); the files were written by the per-sample numpy
#: metrics (MetricsAccumulator.update) before the in-kernel metrics replaced them
REFERENCES = {
    "lin": ("2,0.5,0", ["--set", "friction.mu_max=0.1:0.6:4", "--set", "controller.kp=0.03:0.2:3"]),
    "rot": ("0,0,3", ["--set", "friction.mu_max=0.1:0.6:3"]),
    "lhs": (
        "1,-1,0.5",
        ["--sample", "lhs:7", "--set", "robot.mass_kg=10:25", "--set", "friction.mu_max=0.2:0.8"],
    ),
}


@pytest.mark.parametrize("name", sorted(REFERENCES))
def test_sweep_csv_matches_the_stored_reference(name: str, tmp_path: Path) -> None:
    command, items = REFERENCES[name]
    argv = ["sweep", "--preset", "none", "--duration", "0.4", f"--command={command}", *items]
    assert main([*argv, "--no-figure", "--out", str(tmp_path)]) == 0
    expected = (DATA / f"sweep_reference_{name}.csv").read_bytes()
    assert (tmp_path / "sweep.csv").read_bytes() == expected


@pytest.mark.parametrize(
    "command", [BodyCommand(2, 0.5, 0), BodyCommand(0, 0, 3), BodyCommand(0, 0, 0)]
)
def test_in_kernel_metrics_equal_per_sample_numpy_bit_for_bit(command: BodyCommand) -> None:
    base = RobotParams()
    params = [
        base.replace(**{"friction.mu_max": mu, "robot.mass_kg": m})
        for mu in np.linspace(0.05, 0.9, 8)
        for m in (10.0, 18.0, 30.0)
    ]  # 24 robots: the threaded kernel
    sampling = plan_sampling(base.controller.rate_hz, 0.3, 0.002)
    numpy_acc = MetricsAccumulator(command, len(params))

    def feed(block: np.ndarray) -> None:
        for sample in block:
            numpy_acc.update(sample)

    run_batch(params, command, sampling, feed)
    expected = numpy_acc.result()
    got = run_metrics(params, command, sampling).result()
    for name in METRIC_COLUMNS:
        assert got[name].tobytes() == expected[name].tobytes(), name
    moving = command.linear_speed_mps > 0 or command.omega_radps != 0
    assert (got["energy_drawn_j"] > 0).all() == moving  # the robots did move (or rest)


def test_run_needs_the_first_sample() -> None:
    from omnid.offline.run import start_robots

    command = BodyCommand(1, 0, 0)
    robots = start_robots([RobotParams()], command)
    with pytest.raises(ValueError, match="first sample"):
        MetricsAccumulator(command, 1).run(robots, 1, 10)


def test_chunk_params_equal_replace_per_variant() -> None:
    from omnid.offline.variants import chunk_params

    base = RobotParams()
    keys = ("friction.mu_max", "robot.mass_kg", "encoder.lines_per_rev")
    integer = (False, False, True)
    values = np.array([[0.2, 12.0, 500.0], [0.2, 14.0, 1000.4], [0.3, 12.0, 500.0]] * 2)
    got = chunk_params(base, keys, integer, values)
    expected = [
        base.replace(**{keys[0]: r[0], keys[1]: r[1], keys[2]: round(r[2])}) for r in values
    ]
    assert got == expected
    assert got[1].encoder.lines_per_rev == 1000 and got[2].friction.mu_max == 0.3
    assert got[0].friction is got[1].friction  # a section built once per distinct value
