"""``omnid excite`` against the real daemon in-process (virtual bus, lockstep): the log it writes
parses with python-can's CanutilsLogReader and holds its commands and the emulator's feedback,
in simulated time; the robot is stopped at the end and on Ctrl+C; a bus that may reach a real
robot is refused without --i-have-space."""

from __future__ import annotations

import _thread
import statistics
import struct
import threading
import uuid
from collections.abc import Iterator
from pathlib import Path

import can
import pytest

from omnid.cli import main
from omnid.config import load_config
from omnid.daemon.busio import from_message
from omnid.daemon.runner import setup_from_config
from omnid.protocol import CommandAll, ProtocolParams, load_protocol
from tests.daemon.daemon_harness import FEEDBACK_IDS, RunningDaemon, make_setup
from tests.support import leak_check

COMMAND_IDS = (0x201, 0x202, 0x203)
DATA = Path(__file__).resolve().parents[1] / "protocol" / "data"


@pytest.fixture(autouse=True)
def no_bus_left_open() -> Iterator[None]:
    """Fail a test that leaves a virtual bus or a daemon reader thread behind."""
    with leak_check.nothing_left_open(("omnid-can-rx",), join_s=0.5):
        yield


def channel() -> str:
    return f"excite-{uuid.uuid4().hex[:8]}"


def read_log(path: Path) -> list[can.Message]:
    return list(can.io.CanutilsLogReader(path))


def command_of(msg: can.Message) -> tuple[float, int]:
    """(TargetSpeed rpm, Mode) of an MCn_Command."""
    raw, mode = struct.unpack_from("<iB", bytes(msg.data))
    return raw / 10.0, mode


def speed_rpm(msg: can.Message) -> int:
    """ActualSpeed of an MCn_Feedback, rpm."""
    return int(struct.unpack_from("<h", bytes(msg.data), 4)[0])


def test_a_bus_that_may_reach_a_real_robot_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "x.log"
    argv = ["excite", "--interface", "socketcan", "--channel", "can0", "--log", str(log)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("omnid excite: error: socketcan:can0 may be a real robot")
    assert "--i-have-space" in err
    assert not log.exists()
    assert main(["excite", "--socketcand", "192.0.2.1", "--channel", "can1"]) == 2
    assert "socketcand:can1 may be a real robot" in capsys.readouterr().err


def test_lockstep_run_logs_commands_and_feedback_and_stops_the_robot(tmp_path: Path) -> None:
    ch, log = channel(), tmp_path / "excite.log"
    with RunningDaemon(make_setup(ch, ["daemon.lockstep=true"])):
        argv = ["excite", "--interface", "virtual", "--channel", ch, "--lockstep",
                "--duration-s", "3.6", "--stop-s", "0.5", "--log", str(log)]  # fmt: skip
        assert main(argv) == 0
    frames = read_log(log)
    by_id = {i: [m for m in frames if m.arbitration_id == i] for i in (*COMMAND_IDS, *FEEDBACK_IDS)}
    rows = 360 + 50  # 18 segments of 0.2 s, then 0.5 s of zero commands, every 10 ms
    assert [len(by_id[i]) for i in COMMAND_IDS] == [rows] * 3
    assert [len(by_id[i]) for i in FEEDBACK_IDS] == [rows * 10] * 3  # one per Sync (1 ms)
    assert sum(m.arbitration_id == 0x080 for m in frames) == rows * 10
    # the first commands: wheel 1 alone at the step's amplitude, speed mode, counter 0
    first = [bytes(by_id[i][0].data).hex().upper() for i in COMMAND_IDS]
    assert first == ["9221000001000000", "0000000001000000", "0000000001000000"]
    assert [m.is_rx for m in frames[:4]] == [False] * 4
    # simulated time: the last feedback 4.1 s after the first command, stamps in order
    stamps = [m.timestamp for m in frames]
    assert stamps == sorted(stamps)
    assert by_id[0x181][-1].timestamp - frames[0].timestamp == pytest.approx(rows * 0.01)
    # the wheels moved during the manoeuvre, and the robot stands still at the end
    assert max(abs(speed_rpm(m)) for m in by_id[0x181]) > 500
    assert all(command_of(by_id[i][-1]) == (0.0, 1) for i in COMMAND_IDS)
    assert all(abs(speed_rpm(by_id[i][-1])) < 40 for i in FEEDBACK_IDS), [
        speed_rpm(by_id[i][-1]) for i in FEEDBACK_IDS
    ]


def test_ctrl_c_stops_the_robot_and_keeps_the_log(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ch, log = channel(), tmp_path / "cut.log"
    done = threading.Event()

    def ctrl_c_once_recording() -> None:  # SIGINT's KeyboardInterrupt, 0.3 s into the log
        while not done.is_set():
            if log.exists() and log.stat().st_size > 0:
                done.wait(0.3)
                _thread.interrupt_main()
                return
            done.wait(0.01)

    watcher = threading.Thread(target=ctrl_c_once_recording)
    with RunningDaemon(make_setup(ch, ["daemon.lockstep=true"])):
        argv = ["excite", "--interface", "virtual", "--channel", ch, "--lockstep",
                "--log", str(log)]  # fmt: skip
        watcher.start()
        try:
            assert main(argv) == 130
        finally:
            done.set()
            watcher.join()
    out = capsys.readouterr()
    assert "interrupted, robot stopped" in out.out and "interrupted" in out.err
    frames = read_log(log)
    commands = [m for m in frames if m.arbitration_id in COMMAND_IDS]
    assert 150 < len(commands) < 60 * 100 * 3  # cut short of the 60 s manoeuvre
    assert all(command_of(m) == (0.0, 1) for m in commands[-50 * 3 :])  # --stop-s 0.5
    assert max(abs(speed_rpm(m)) for m in frames if m.arbitration_id == 0x181) > 100
    # stopped: each wheel's mean speed over its last 20 feedback frames (one frame's speed is
    # quantised to 30 rpm per encoder count in 1 ms; a near-stopped wheel reads -60, 0 or 30)
    last = [[speed_rpm(m) for m in frames if m.arbitration_id == i][-20:] for i in FEEDBACK_IDS]
    assert all(abs(statistics.fmean(speeds)) < 40 for speeds in last), last


def test_lockstep_without_an_emulator_answering_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "lonely.log"
    argv = ["excite", "--interface", "virtual", "--channel", channel(), "--lockstep",
            "--lockstep-timeout-s", "0.2", "--log", str(log)]  # fmt: skip
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert "no Feedback answered Sync 10 within 0.2 s" in err
    assert "is `omnid run --lockstep` running on" in err
    assert [m.arbitration_id for m in read_log(log)] == [*COMMAND_IDS, *[0x080] * 10]


def test_an_existing_log_is_kept_and_bad_limits_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "kept.log"
    log.write_text("old\n")
    base = ["excite", "--interface", "virtual", "--channel", channel()]
    assert main([*base, "--log", str(log)]) == 2
    assert "exists: choose another --log or add --overwrite" in capsys.readouterr().err
    assert log.read_text() == "old\n"
    assert main([*base, "--log", str(tmp_path / "a.log"), "--duration-s", "2"]) == 2
    assert "at least 3.6 s" in capsys.readouterr().err
    assert main([*base, "--log", str(tmp_path / "b.log"), "--max-motor-rpm", "20000"]) == 2
    assert "above what the controllers accept" in capsys.readouterr().err
    assert main([*base, "--log", str(tmp_path / "c.log"), "--axes", "vz"]) == 2
    assert "--axes: unknown or none ['vz']" in capsys.readouterr().err


def test_a_users_dbc_and_id_offset_in_realtime(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """acme's boards (one command frame for all three, no Sync) at ID offset 0x20, realtime."""
    ch, log = channel(), tmp_path / "acme.log"
    sets = [f"protocol.dbc='{DATA / 'acme.dbc'}'", "protocol.id_offset=0x20"]
    cfg = load_config(preset=None, files=[DATA / "acme.toml"], env={},
                      sets=['bus.interface="virtual"', f'bus.channel="{ch}"', *sets])  # fmt: skip
    options = ["--config", str(DATA / "acme.toml"), *(a for s in sets for a in ("--set", s))]
    base = ["excite", "--interface", "virtual", "--channel", ch, *options]
    assert main([*base, "--lockstep", "--log", str(tmp_path / "no.log")]) == 2
    assert "--lockstep needs the protocol to map sync frames" in capsys.readouterr().err
    assert not (tmp_path / "no.log").exists()
    assert main(["excite", "--interface", "virtual", "--channel", ch, "--lockstep",
                 "--period-s", "0.0125", "--log", str(tmp_path / "no.log")]) == 2  # fmt: skip
    assert "whole multiple of controller.feedback_period_s (0.001 s)" in capsys.readouterr().err
    with RunningDaemon(setup_from_config(cfg)):
        argv = [*base, "--patterns", "step", "--axes", "vx", "--duration-s", "0.6",
                "--stop-s", "0.1", "--log", str(log)]  # fmt: skip
        assert main(argv) == 0
    proto = load_protocol(cfg.build(ProtocolParams))
    frames = read_log(log)
    sent = [proto.decode(from_message(m)) for m in frames if m.arbitration_id == 0x120]
    assert 40 <= len(sent) <= 70  # 0.7 s every 10 ms, rows more than a period late skipped
    assert all(isinstance(c, CommandAll) and c.mode == 1 for c in sent)
    assert isinstance(sent[0], CommandAll) and isinstance(sent[-1], CommandAll)
    assert sent[0].target_motor_rpm == (-496.0, 496.0, 0.0)  # -496.2 rpm in whole rpm
    assert sent[-1].target_motor_rpm == (0.0, 0.0, 0.0)
    assert sum(m.arbitration_id == 0x331 for m in frames) > 100  # Wheel1_Fb, 1 kHz
