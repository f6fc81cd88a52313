"""omnid simulate and omnid sweep on a field: a robot drives at the ball, kicks it once, scores."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from omnid.cli import main
from omnid.physics.kicker import pulse
from omnid.physics.world_params import KickerParams

FIELD = [
    "--set",
    'field.preset="msl"',
    "--set",
    "robot.start_x_m=7.5",
    "--set",
    "ball.start_x_m=8",
    "--command",
    "1,0,0",
    "--duration",
    "1.5",
]


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _kick_speed(efficiency: float, pulse_ms: float) -> float:
    k = KickerParams(efficiency=efficiency)
    energy, _ = pulse(k, k.max_voltage_v, pulse_ms * 1e-3)
    return math.sqrt(2 * efficiency * energy / 0.43)


def test_simulate_on_a_field_kicks_once_at_the_capacitor_s_speed_and_scores(tmp_path: Path) -> None:
    out = tmp_path / "kick"
    argv = ["simulate", *FIELD, "--kick", "8", "--no-figure", "--no-mcap", "--out", str(out)]
    assert main(argv) == 0
    events = _rows(out / "events.csv")
    kinds = [e["kind"] for e in events]
    assert kinds.count("kick") == 1 and kinds.count("goal") == 1
    assert kinds.index("kick") < kinds.index("goal")
    kick = events[kinds.index("kick")]
    assert float(kick["value"]) == pytest.approx(_kick_speed(0.06, 8.0), rel=1e-8)
    balls = _rows(out / "ball.csv")
    trace = _rows(out / "trace.csv")
    assert len(balls) == len(trace) == 1501  # t = 0 and every 1 ms sample
    assert float(balls[-1]["x_m"]) > 11.0 and float(balls[-1]["in_goal"]) == 1.0
    again = tmp_path / "again"
    assert main([*argv[:-1], str(again)]) == 0
    assert (again / "ball.csv").read_bytes() == (out / "ball.csv").read_bytes()


def test_a_robot_with_a_polygon_footprint_kicks_from_its_front_face(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The footprint from the command line (TOML string): a robot whose front face is 0.15 m
    ahead of its centre, the ball 0.28 m ahead: the kicker's light barrier sees it at once (a
    circle's plate would be at 0.25 m, and the ball inside the circle: refused)."""
    poly = '"0.15 0.2; -0.25 0.2; -0.25 -0.2; 0.15 -0.2"'
    polygon = ["--set", f"robot.footprint_polygon_m={poly}"]
    argv = ["simulate", *FIELD, "--set", "ball.start_x_m=7.78", "--kick", "8", "--duration", "0.2"]
    argv += ["--no-figure", "--no-mcap", "--out"]
    assert main([*argv, str(tmp_path / "poly"), *polygon]) == 0
    kick = next(e for e in _rows(tmp_path / "poly" / "events.csv") if e["kind"] == "kick")
    assert float(kick["t_s"]) <= 0.002
    assert main([*argv, str(tmp_path / "circle")]) == 2
    assert "overlaps the ball" in capsys.readouterr().err


def test_a_sweep_on_a_field_is_each_variant_s_own_world_in_one_batch(tmp_path: Path) -> None:
    argv = ["sweep", *FIELD, "--kick", "8", "--set", "kicker.efficiency=0.02:0.08:2"]
    assert (
        main([*argv, "--set", "ball.rolling_resistance=0.01:0.05:2", "--out", str(tmp_path)]) == 0
    )
    rows = _rows(tmp_path / "sweep.csv")
    assert [float(r["kicker.efficiency"]) for r in rows] == [0.02, 0.02, 0.08, 0.08]
    for r in rows:
        expected = _kick_speed(float(r["kicker.efficiency"]), 8.0)
        assert float(r["kick_speed_mps"]) == pytest.approx(expected, rel=1e-8)
        assert float(r["goal"]) == 1.0
    assert float(rows[2]["goal_t_s"]) < float(rows[0]["goal_t_s"])  # the faster kick scores first
    # a variant in the batch equals the same variant simulated alone
    alone = tmp_path / "alone"
    sets = ["--set", "kicker.efficiency=0.08", "--set", "ball.rolling_resistance=0.05"]
    assert (
        main(
            [
                "simulate",
                *FIELD,
                *sets,
                "--kick",
                "8",
                "--no-figure",
                "--no-mcap",
                "--out",
                str(alone),
            ]
        )
        == 0
    )
    ball = _rows(alone / "ball.csv")[-1]
    start = (8.0, 0.0)
    travel = math.hypot(float(ball["x_m"]) - start[0], float(ball["y_m"]) - start[1])
    assert float(rows[3]["ball_travel_m"]) == pytest.approx(travel, abs=5e-8)  # %.9g of x, y


def test_a_world_sweep_gives_the_same_rows_in_chunks_and_on_dask(tmp_path: Path) -> None:
    """Each chunk is one batch of worlds; the rows do not depend on the chunking or on where a
    chunk runs (a local Dask cluster of two worker processes, its dashboard port held)."""
    grid = ["--kick", "8", "--set", "kicker.efficiency=0.02:0.08:3"]
    grid += ["--set", "ball.rolling_resistance=0.01:0.05:2"]

    def sweep(name: str, *extra: str) -> bytes:
        out = tmp_path / name
        assert main(["sweep", *FIELD, *grid, *extra, "--no-figure", "--out", str(out)]) == 0
        return (out / "sweep.csv").read_bytes()

    whole = sweep("whole")
    header, *rows = whole.decode().splitlines()
    assert header.split(",")[:3] == ["variant", "kicker.efficiency", "ball.rolling_resistance"]
    assert [r.split(",")[0] for r in rows] == [str(i) for i in range(6)]
    assert sweep("chunked", "--chunk-size", "4") == whole
    pytest.importorskip("distributed")
    from tests.cli.test_cli_sweep_chunks import DASK_DASHBOARD_PORT, _port_held

    with _port_held(DASK_DASHBOARD_PORT):
        assert sweep("dask", "--dask", "local:2", "--chunk-size", "2") == whole


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["simulate", "--kick", "5", "--out", "{out}"], "--kick needs a field"),
        (["simulate", *FIELD, "--kick", "20", "--out", "{out}"], "a pulse in (0, 10] ms"),
        (
            ["sweep", *FIELD, "--set", "ball.start_x_m=7.6:8:2", "--out", "{out}"],
            "overlaps the ball",
        ),
        (
            ["sweep", *FIELD, "--set", "kicker.efficiency=0.5:2:2", "--out", "{out}"],
            "kicker.efficiency",
        ),
        (
            ["simulate", "--set", 'field.preset="msl"', "--out", "{out}"],
            "overlaps the ball",
        ),
    ],
)
def test_bad_world_runs_are_usage_or_configuration_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    code = main([a.replace("{out}", str(tmp_path)) for a in argv])
    assert code == 2
    assert message in capsys.readouterr().err
