"""Robustness: clock jumps, missing frames, a foreign node, the wrong protocol, short/flat logs,
Ctrl+C, and the command line."""

from __future__ import annotations

import io
import math
import re
from pathlib import Path

import can
import numpy as np
import pytest

from omnid.cli import main
from omnid.config import load_config
from omnid.errors import UsageError
from omnid.identify.decoded import decode_log
from omnid.identify.keys import DEFAULT_KEYS
from omnid.identify.logs import read_candump, read_log
from omnid.identify.session import identify
from omnid.identify.synthetic import Manoeuvre, Noise, generate_log, steps, write_candump
from omnid.nodes import FirmwareParams
from omnid.protocol import load_default_protocol
from tests.identify.logs import base_config


@pytest.fixture(scope="module")
def messages() -> tuple[can.Message, ...]:
    cfg = base_config()
    gen = generate_log(
        cfg.robot_params(), steps(1.5, seed=4), load_default_protocol(), cfg.build(FirmwareParams)
    )
    return gen.messages


def _write(tmp_path: Path, name: str, msgs: list[can.Message]) -> Path:
    path = tmp_path / name
    write_candump(path, msgs)
    return path


def test_a_clock_jump_is_removed_with_a_warning(tmp_path: Path, messages) -> None:
    msgs = list(messages)
    half = len(msgs) // 2
    jumped = [
        can.Message(
            timestamp=m.timestamp + (3600.0 if i >= half else 0.0),
            arbitration_id=m.arbitration_id,
            is_extended_id=False,
            data=m.data,
        )
        for i, m in enumerate(msgs)
    ]
    text = _write(tmp_path, "jump.log", jumped).read_text().splitlines()
    backwards = tmp_path / "back.log"  # the writer never writes a backward step: edit the text
    stamp = float(text[half + 10].split(")")[0][1:]) - 7200.0
    text[half + 10 :] = [
        f"({float(line.split(')')[0][1:]) - 7200.0:.6f}){line.split(')', 1)[1]}"
        for line in text[half + 10 :]
    ]
    backwards.write_text("\n".join(text) + "\n")
    for path in (tmp_path / "jump.log", backwards):
        log = read_candump(path)
        assert any("clock jump" in w for w in log.warnings)
        assert log.duration_s < 2.0
        assert np.all(np.diff(log.times_s) >= 0)
    assert stamp > 0


def test_missing_frames_and_a_foreign_node_still_decode(tmp_path: Path, messages) -> None:
    rng = np.random.default_rng(0)
    kept = [m for m in messages if rng.uniform() > 0.3]
    foreign = [
        can.Message(timestamp=m.timestamp, arbitration_id=0x555, is_extended_id=False, data=b"\1")
        for m in kept[::20]
    ]
    path = _write(tmp_path, "lossy.log", sorted(kept + foreign, key=lambda m: m.timestamp))
    data = decode_log(read_log(path), load_default_protocol())
    assert set(data.feedback) == {1, 2, 3}
    assert any("0x555" in w and "did not decode" in w for w in data.warnings)


def test_a_log_of_another_protocol_is_refused_naming_what_did_not_decode(tmp_path: Path) -> None:
    msgs = [
        can.Message(timestamp=1.0 + k * 1e-3, arbitration_id=0x100 + k % 4, data=b"\0" * 8)
        for k in range(2000)
    ]
    path = _write(tmp_path, "other.log", msgs)
    with pytest.raises(UsageError, match=r"no frame decodes .*0x100"):
        decode_log(read_log(path), load_default_protocol())


def test_a_file_that_is_not_a_candump_log_is_a_usage_error(tmp_path: Path) -> None:
    path = tmp_path / "junk.log"
    path.write_text("hello world\n")
    with pytest.raises(UsageError, match="not a candump -L log"):
        read_candump(path)


def test_too_short_and_too_flat_logs_are_refused(tmp_path: Path) -> None:
    cfg = base_config()
    proto, fw, params = load_default_protocol(), cfg.build(FirmwareParams), cfg.robot_params()
    short = generate_log(params, steps(0.5), proto, fw, Noise(drop_rate=0.0)).messages
    with pytest.raises(UsageError, match="too short"):
        decode_log(read_log(_write(tmp_path, "short.log", list(short))), proto)
    still = Manoeuvre((0.0,), ((0.0, 0.0, 0.0),), 1.2)
    flat = generate_log(params, still, proto, fw, Noise(drop_rate=0.0)).messages
    with pytest.raises(UsageError, match="too flat"):
        decode_log(read_log(_write(tmp_path, "flat.log", list(flat))), proto)


def test_ctrl_c_during_the_fit_keeps_the_best_point_so_far(tmp_path: Path, messages) -> None:
    path = _write(tmp_path, "run.log", list(messages))
    seen: list[str] = []

    def progress(text: str) -> None:
        seen.append(text)
        if sum("evaluation" in s for s in seen) == 2 and "evaluation" in text:
            raise KeyboardInterrupt  # Ctrl+C once, in the middle of the trust-region stage

    ident = identify([path], base_config(), keys=["robot.mass_kg"], progress=progress)
    assert ident.result.interrupted
    assert any("interrupted" in s for s in seen)
    assert ident.result.cost <= ident.result.start_cost


def test_a_later_start_far_above_the_best_is_abandoned(
    tmp_path: Path, messages, monkeypatch
) -> None:
    from omnid.identify import fit

    path = _write(tmp_path, "run.log", list(messages))
    keys = ["robot.mass_kg", "friction.mu_max"]
    seen: list[str] = []
    cut = identify([path], base_config(), keys=keys, samples=4, starts=2, progress=seen.append)
    second = [s for s in seen if s.startswith("start 2/2")]
    done = re.match(r"start 2/2 abandoned after (\d+) evaluations: cost", second[-1])
    assert done and fit.ABANDON_AFTER <= int(done[1]) <= fit.ABANDON_AFTER + 1, second[-1]
    assert not any(s.startswith("start 1/2 abandoned") for s in seen)
    monkeypatch.setattr(fit, "ABANDON_FACTOR", math.inf)  # the rule off: both starts run out
    seen.clear()
    whole = identify([path], base_config(), keys=keys, samples=4, starts=2, progress=seen.append)
    assert not any("abandoned" in s for s in seen)
    assert cut.result.evaluations < whole.result.evaluations
    # what the abandoned start would have found is no better than what was kept
    assert cut.result.cost <= 1.01 * whole.result.cost, (cut.result.cost, whole.result.cost)


def test_the_command_line_writes_an_overlay_omnid_run_accepts(tmp_path: Path, messages) -> None:
    path = _write(tmp_path, "run.log", list(messages))
    out = tmp_path / "fit"
    code = main(
        [
            "identify",
            str(path),
            "--fit",
            "motor.resistance_ohm",
            "--samples",
            "2",
            "--starts",
            "1",
            "--max-evaluations",
            "3",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    config = load_config(files=[out / "fitted.toml"])
    assert config.source("motor.resistance_ohm") == f"file:{out / 'fitted.toml'}"
    assert "## Parameters" in (out / "report.md").read_text()
    fitted = str(out / "fitted.toml")
    assert main(["config", "check", fitted]) == 0  # validated as omnid run loads it
    sim = tmp_path / "sim"
    assert (
        main(
            ["simulate", "--config", fitted, "--duration", "0.05", "--no-figure", "--out", str(sim)]
        )
        == 0
    )


def test_the_command_line_names_a_missing_file_and_an_unknown_key(tmp_path: Path, capsys) -> None:
    assert main(["identify", str(tmp_path / "nope.log"), "--out", str(tmp_path)]) == 2
    assert "no such file" in capsys.readouterr().err
    log = tmp_path / "a.log"
    log.write_text("(1.0) can0 201#0000000001000000\n")
    assert main(["identify", str(log), "--fit", "motor.resistanc", "--out", str(tmp_path)]) == 2


def test_the_help_default_keys_are_the_fit_defaults() -> None:
    from omnid.cli.identify import DEFAULT_FIT

    assert tuple(DEFAULT_FIT.split(",")) == DEFAULT_KEYS


def test_the_can_frames_of_an_mcap_recording_are_read(tmp_path: Path, messages) -> None:
    import json

    from mcap.writer import Writer

    path = tmp_path / "run.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        schema = writer.register_schema("omnid.CanFrame", "jsonschema", b"{}")
        channel = writer.register_channel("/omnid/robot/can", "json", schema)
        t0 = messages[0].timestamp
        for m in messages:
            body = {
                "t_s": m.timestamp - t0,
                "id": m.arbitration_id,
                "extended": False,
                "data": bytes(m.data).hex(),
            }
            ns = int((m.timestamp - t0) * 1e9)
            writer.add_message(channel, ns, json.dumps(body).encode(), ns)
        writer.finish()
    log = read_log(path)
    assert len(log.frames) == len(messages)
    data = decode_log(log, load_default_protocol())
    assert set(data.feedback) == {1, 2, 3}


def test_the_command_to_effect_delay_is_estimated(tmp_path: Path, messages) -> None:
    from omnid.identify.session import drive_reader, load_run

    command_ids = {0x201, 0x202, 0x203}
    early = [  # the host's clock stamps its commands 20 ms before they act
        can.Message(
            timestamp=m.timestamp - (0.02 if m.arbitration_id in command_ids else 0.0),
            arbitration_id=m.arbitration_id,
            is_extended_id=False,
            data=m.data,
        )
        for m in messages
    ]
    path = _write(tmp_path, "late.log", sorted(early, key=lambda m: m.timestamp))
    config = base_config()
    run = load_run(path, None, config, drive_reader(config))
    delay = run.signals.estimate_delay(run.trace([config.robot_params()]))
    assert delay == pytest.approx(0.02, abs=0.002)


def test_a_pose_file_without_its_header_is_a_usage_error(tmp_path: Path) -> None:
    from omnid.identify.logs import read_pose_csv

    path = tmp_path / "p.csv"
    path.write_text("0,0,0,0\n1,1,0,0\n")
    with pytest.raises(UsageError, match="t,x,y,heading"):
        read_pose_csv(path)


def test_a_log_of_a_moved_protocol_decodes_with_its_configuration(tmp_path: Path) -> None:
    from omnid.identify.session import drive_protocol

    moved = base_config().override({"protocol.id_offset": 0x10}, "test")
    protocol = drive_protocol(moved)
    gen = generate_log(
        moved.robot_params(), steps(1.2, seed=6), protocol, moved.build(FirmwareParams)
    )
    path = _write(tmp_path, "moved.log", list(gen.messages))
    assert set(decode_log(read_log(path), protocol).feedback) == {1, 2, 3}
    with pytest.raises(UsageError, match=r"no frame decodes with protocol .*0x191"):
        decode_log(read_log(path), drive_protocol(base_config()))


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_the_progress_redraws_one_bar_line_on_a_terminal_and_prints_lines_elsewhere() -> None:
    from omnid.cli.identify import FitProgress

    lines = [
        "global stage: 9 candidates in one batch",
        "start 1/1, evaluation 2, cost 0.5 (best 0.4)",
        "start 1/1, evaluation 7, cost 0.1 (best 0.1)",
        "uncertainty: 5 rows",
    ]
    tty = _Terminal()
    bar = FitProgress(starts=1, max_evaluations=4, stream=tty)  # at most 2 + 2 * 4 = 10 batches
    for line in lines:
        bar(line)
    bar.close()
    assert tty.getvalue() == (
        "omnid identify: global stage: 9 candidates in one batch\n"
        "\r\033[Komnid identify: [####----------------] 2/10 start 1/1, evaluation 2, cost 0.5 "
        "(best 0.4)"
        "\r\033[Komnid identify: [##############------] 7/10 start 1/1, evaluation 7, cost 0.1 "
        "(best 0.1)"
        "\nomnid identify: uncertainty: 5 rows\n"
    )
    plain = io.StringIO()
    log = FitProgress(starts=1, max_evaluations=4, stream=plain)
    for line in lines:
        log(line)
    log.close()
    assert plain.getvalue() == "".join(f"omnid identify: {line}\n" for line in lines)
