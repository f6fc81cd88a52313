"""CiA 402 logs: decoded with the EDS mapping and the log's own SDO writes, replayed into the
cia402 profile's drives, fitted; the errors of a log of another protocol or without targets.

The logs are made by the ``canopen`` library's master driving omnid's cia402 profile in lockstep
(tests/identify/cia402_logs.py), with 20 mA of current noise and 2 % of the drives' frames lost.
"""

from __future__ import annotations

from pathlib import Path

import can
import numpy as np
import pytest

pytest.importorskip("canopen")

from omnid.cli import main  # noqa: E402
from omnid.config import Config, load_config  # noqa: E402
from omnid.errors import UsageError  # noqa: E402
from omnid.identify.logs import read_candump, read_log  # noqa: E402
from omnid.identify.session import drive_reader, identify, load_run  # noqa: E402
from omnid.identify.synthetic import generate_log, steps, write_candump  # noqa: E402
from omnid.nodes import FirmwareParams  # noqa: E402
from omnid.protocol import load_default_protocol  # noqa: E402
from tests.identify.cia402_logs import Cia402Run, write_cia402_log  # noqa: E402

#: planted values and tolerances. With a 1 ms SYNC cycle (1 kHz TPDOs, as the DBC Feedback) the
#: 2.5 s CSV steps log lands at +0.3 % and +0.02 % (one seed, measured); at a 2 ms cycle the
#: resistance is lost in the speed loop's chatter (flagged), the traction limit is still seen
PLANTED = {"motor.resistance_ohm": (0.42, 0.05), "friction.mu_max": (0.3, 0.05)}
SETS = [f"{k}={v}" for k, (v, _tol) in PLANTED.items()]


def cia402_config(**overrides: object) -> Config:
    """The preset with the cia402 profile (the fits start from it)."""
    return load_config().override({"protocol.profile": "cia402", **overrides}, "test")


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("cia402")


@pytest.fixture(scope="module")
def csv_log(folder: Path) -> Path:
    """Cyclic synchronous velocity, 1 ms SYNC cycle, TPDO3 remapped to 0x2004 + 0x6077."""
    return write_cia402_log(folder, "csv", SETS, Cia402Run(steps(2.5, seed=2), cycle_us=1000))


@pytest.fixture(scope="module")
def pv_log(folder: Path) -> Path:
    """Profile velocity at 20000 rpm/s (written by SDO), 5 ms SYNC cycle."""
    run = Cia402Run(
        steps(1.5, seed=5), op_mode="PROFILED VELOCITY", cycle_us=5000, profile_rpm_per_s=20000
    )
    return write_cia402_log(folder, "pv", SETS, run)


def test_the_log_decodes_with_the_mapping_its_sdo_writes_set_up(csv_log: Path) -> None:
    data = drive_reader(cia402_config()).decode(read_log(csv_log))
    assert not [w for w in data.warnings if "did not decode" in w]  # TPDO3 followed
    assert {(m.name, m.node) for m in data.measured} == {
        (name, n) for name in ("speed", "counts", "current") for n in (1, 2, 3)
    }
    counts = data.counts
    assert counts["SYNC"] > 2500 and counts["RPDO"] > 7000
    # TPDO1-3 of three drives at every SYNC once enabled, 2 % of them lost
    assert 0.9 * 9 * 2500 < counts["TPDO"] < 9 * counts["SYNC"]
    current = next(m for m in data.measured if m.name == "current" and m.node == 1)
    assert np.allclose(current.values * 1e3, np.round(current.values * 1e3))  # 0x2004 in mA
    assert 5.0 < np.max(np.abs(current.values)) <= 10.0 + 0.1  # the 10 A current limit
    target_rpm = data.command_rpm[1][1]
    assert np.ptp(target_rpm) > 500


def test_planted_parameters_are_recovered_from_a_cia402_log(csv_log: Path) -> None:
    ident = identify([csv_log], cia402_config(), keys=list(PLANTED), samples=4, starts=1)
    for i, (key, (true, tol)) in enumerate(PLANTED.items()):
        value = ident.result.values[key]
        assert abs(value / true - 1) <= tol, (key, value, true)
        assert key not in ident.result.unidentifiable
        lo, hi = ident.result.interval(i)
        assert lo < value < hi
    assert ident.result.cost < 0.2 * ident.result.start_cost


def test_profile_velocity_ramps_and_sdo_writes_replay_to_the_logged_tpdos(pv_log: Path) -> None:
    config = cia402_config()
    loaded = load_run(pv_log, None, config, drive_reader(config))
    truth = config.override({k: v for k, (v, _tol) in PLANTED.items()}, "truth")
    traces = loaded.trace([truth.robot_params(), config.robot_params()])
    at_truth = loaded.signals.rms_errors(traces, 0)
    at_preset = loaded.signals.rms_errors(traces, 1)
    for wheel in (1, 2, 3):
        # the replay's drives ramp at the 20000 rpm/s the log wrote by SDO: at the truth only
        # the noise and the encoder's 30 rpm speed quantum are left
        assert at_truth[f"current wheel {wheel}"] < 0.04
        assert at_truth[f"speed wheel {wheel}"] < 12.0
        assert at_truth[f"counts wheel {wheel}"] < 3.0
        assert at_preset[f"counts wheel {wheel}"] > 10 * at_truth[f"counts wheel {wheel}"]


def test_a_log_that_starts_with_the_drives_running_replays_from_there(
    pv_log: Path, tmp_path: Path
) -> None:
    """Cut the profile velocity log where the master, its drives enabled, sets the cycle period:
    no NMT, no enabling, no mode write left; the replay starts the drives as the first TPDOs
    show them (the mode is the EDS default, which the log used)."""
    log = read_candump(pv_log)
    cut = next(
        i
        for i, f in enumerate(log.frames)
        if f.can_id == 0x601 and f.data[:4] == bytes([0x23, 0x06, 0x10, 0x00])
    )
    kept = [
        can.Message(timestamp=float(t), arbitration_id=f.can_id, is_extended_id=False, data=f.data)
        for t, f in zip(log.times_s[cut:], log.frames[cut:], strict=True)
    ]
    path = tmp_path / "running.log"
    write_candump(path, kept)
    config = cia402_config()
    loaded = load_run(path, None, config, drive_reader(config))
    notes = [w for w in loaded.data.warnings if "running" in w]
    assert len(notes) == 3 and "operation enabled in the EDS default mode 3" in notes[0]
    assert loaded.data.inputs[0][1].data == bytes([0x01, 0x01])  # NMT start node 1 at t = 0
    truth = config.override({k: v for k, (v, _tol) in PLANTED.items()}, "truth")
    errors = loaded.signals.rms_errors(loaded.trace([truth.robot_params()]))
    assert max(errors[f"counts wheel {n}"] for n in (1, 2, 3)) < 3.0
    assert max(errors[f"current wheel {n}"] for n in (1, 2, 3)) < 0.04


def test_a_cia402_log_read_with_the_dbc_profile_names_what_did_not_decode(
    csv_log: Path,
) -> None:
    with pytest.raises(
        UsageError, match=r"no Feedback frame decodes .*0x18[123] .*wrong_dlc.*profile = \"cia402\""
    ):
        identify([csv_log], load_config(), keys=["friction.mu_max"])


def test_a_dbc_log_read_with_the_cia402_profile_names_what_did_not_decode(
    tmp_path: Path,
) -> None:
    cfg = load_config()
    gen = generate_log(
        cfg.robot_params(), steps(1.2, seed=4), load_default_protocol(), cfg.build(FirmwareParams)
    )
    path = tmp_path / "dbc.log"
    write_candump(path, gen.messages)
    with pytest.raises(
        UsageError, match=r"no TPDO decodes as CiA 402 of node IDs 1, 2, 3 .*0x18[123] .*dbc"
    ):
        drive_reader(cia402_config()).decode(read_log(path))
    foreign = tmp_path / "foreign.log"
    write_candump(
        foreign,
        [
            can.Message(
                timestamp=1 + k / 1e3, arbitration_id=0x123, is_extended_id=False, data=b"1"
            )
            for k in range(50)
        ],
    )
    with pytest.raises(UsageError, match=r"no frame decodes as CiA 402 .*0x123 \(50\).*unknown_id"):
        drive_reader(cia402_config()).decode(read_log(foreign))


def test_a_cia402_log_without_the_hosts_targets_is_refused(csv_log: Path, tmp_path: Path) -> None:
    log = read_candump(csv_log)
    kept = [  # no RPDO (0x200 + id), no SDO write of the target velocity 0x60FF
        can.Message(timestamp=float(t), arbitration_id=f.can_id, is_extended_id=False, data=f.data)
        for t, f in zip(log.times_s, log.frames, strict=True)
        if f.can_id & 0x780 != 0x200 and f.data[1:3] != b"\xff\x60"
    ]
    path = tmp_path / "no-targets.log"
    write_candump(path, kept)
    with pytest.raises(UsageError, match=r"no target velocity 0x60FF .*RPDOs and SYNCs"):
        drive_reader(cia402_config()).decode(read_log(path))


def test_the_decoder_follows_sdo_remapping_and_samples_at_the_sync(tmp_path: Path) -> None:
    """A hand-written log: TPDO2 of node 1 remapped by SDO to position actual + motor current
    (mA); a refused write (abort) leaves TPDO1 as the EDS has it."""
    lines = [
        "(0.000000) can0 000#8100",  # NMT reset node, all
        "(0.000100) can0 701#00",
        "(0.000200) can0 601#2301180181020080",  # 0x1801:1 = 0x80000281 (TPDO2 not valid)
        "(0.000300) can0 581#6001180100000000",
        "(0.000400) can0 601#2F011A0000000000",  # 0x1A01:0 = 0
        "(0.000500) can0 581#60011A0000000000",
        "(0.000600) can0 601#23011A0120006460",  # 0x1A01:1 = 0x60640020 position actual
        "(0.000700) can0 581#60011A0100000000",
        "(0.000800) can0 601#23011A0220000420",  # 0x1A01:2 = 0x20040020 motor current, mA
        "(0.000900) can0 581#60011A0200000000",
        "(0.001000) can0 601#2F011A0002000000",  # 0x1A01:0 = 2
        "(0.001100) can0 581#60011A0000000000",
        "(0.001200) can0 601#2301180181020040",  # 0x1801:1 = 0x40000281 (valid again)
        "(0.001300) can0 581#6001180100000000",
        "(0.001400) can0 601#2F001A0000000000",  # 0x1A00:0 = 0 while TPDO1 is valid:
        "(0.001500) can0 581#80001A0022000008",  # refused (0x08000022)
        "(0.001600) can0 000#0101",  # NMT start node 1
    ]
    for k in range(120):  # 10 ms cycles: RPDO1, SYNC, then TPDO1 and TPDO2 0.3 ms later
        t = 0.01 * (k + 1)
        target = 1000 if k >= 20 else 0
        velocity, position, milliamps = 10 * k, 1000 * k - 5, -250 + k
        rpdo = (0x000F).to_bytes(2, "little") + target.to_bytes(4, "little", signed=True)
        tpdo1 = (0x0627).to_bytes(2, "little") + velocity.to_bytes(4, "little", signed=True)
        tpdo2 = position.to_bytes(4, "little", signed=True) + milliamps.to_bytes(
            4, "little", signed=True
        )
        lines += [
            f"({t:.6f}) can0 201#{rpdo.hex().upper()}",
            f"({t + 0.0001:.6f}) can0 080#",
            f"({t + 0.0003:.6f}) can0 181#{tpdo1.hex().upper()}",
            f"({t + 0.0004:.6f}) can0 281#{tpdo2.hex().upper()}",
        ]
    path = tmp_path / "remap.log"
    path.write_text("\n".join(lines) + "\n")
    data = drive_reader(cia402_config()).decode(read_log(path))
    by_name = {m.name: m for m in data.measured if m.node == 1}
    assert set(by_name) == {"speed", "counts", "current"}
    k = np.arange(120)
    sync_t = 0.01 * (k + 1) + 0.0001
    for m in by_name.values():
        assert np.allclose(m.t_s, sync_t, atol=1e-7)  # sampled at the SYNC before them
    assert np.array_equal(by_name["speed"].values, 10.0 * k)
    assert np.array_equal(by_name["counts"].values, 1000.0 * k)  # from the first sample
    assert np.allclose(by_name["current"].values, (-250 + k) * 1e-3)
    assert data.counts["SDO answer"] == 7 and data.counts["TPDO"] == 240
    assert [round(float(v)) for v in data.command_rpm[1][1][19:21]] == [0, 1000]
    assert len(data.inputs) == 2 + 7 + 240  # NMT, SDO requests, RPDOs and SYNCs
    assert any("no TPDO of node 2" in w for w in data.warnings)


def test_the_command_line_fits_a_cia402_log(pv_log: Path, tmp_path: Path) -> None:
    config = tmp_path / "cia402.toml"
    config.write_text('[protocol]\nprofile = "cia402"\n')
    out = tmp_path / "fit"
    args = ["identify", "--config", str(config), str(pv_log), "--fit", "friction.mu_max"]
    args += ["--samples", "2", "--starts", "1", "--max-evaluations", "3", "--out", str(out)]
    assert main(args) == 0
    fitted = load_config(files=[config, out / "fitted.toml"])
    assert fitted.value("protocol.profile") == "cia402"
    assert fitted.source("friction.mu_max") == f"file:{out / 'fitted.toml'}"
    report = (out / "report.md").read_text()
    assert "| `friction.mu_max` |" in report and "| counts wheel 3 |" in report
    assert (out / "pv-current.png").stat().st_size > 1000


def test_no_figures_writes_the_fit_and_the_report_only(pv_log: Path, tmp_path: Path) -> None:
    config = tmp_path / "cia402.toml"
    config.write_text('[protocol]\nprofile = "cia402"\n')
    out = tmp_path / "fit"
    args = ["identify", "--config", str(config), str(pv_log), "--fit", "friction.mu_max"]
    args += ["--samples", "1", "--starts", "1", "--max-evaluations", "2", "--no-figures"]
    assert main([*args, "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["fitted.toml", "report.md"]
    report = (out / "report.md").read_text()
    assert "| `friction.mu_max` |" in report and "## Figures" not in report
