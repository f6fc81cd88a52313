"""The kicker board on the bus: literal bytes, charging, kicks, counters, flags, timeouts."""

from __future__ import annotations

import math

import cantools
import pytest

from omnid.nodes import DriveView
from omnid.nodes.kicker import KickerBoard, KickerBoardParams, KickerError, kicker_board
from omnid.physics import RobotParams, Robots
from omnid.physics.kicker import pulse
from omnid.physics.world import World
from omnid.physics.world_params import BallParams, FieldParams, KickerParams
from omnid.protocol import CanFrame, Protocol
from omnid.protocol.files import default_dbc_text, load_kicker_protocol
from omnid.protocol.frames import FrameKind, Kick, KickerStatus
from omnid.protocol.roles import ProtocolParams

PHYS = KickerParams()
PLATE_X = 0.25 + 0.11 + 0.002  # a ball touching the plate


def _board(ball_x: float = PLATE_X, **firmware: float) -> tuple[KickerBoard, World]:
    robots = Robots(RobotParams())
    world = World(robots, FieldParams(preset="msl"), BallParams(start_x_m=ball_x))
    proto = load_kicker_protocol(ProtocolParams())
    board = KickerBoard(proto, DriveView(robots, 0), PHYS, KickerBoardParams(**firmware))
    return board, world


def _run(board: KickerBoard, world: World, seconds: float) -> list[CanFrame]:
    """Tick the robot and the board for ``seconds``; returns the board's frames."""
    out: list[CanFrame] = []
    robots = world.robots
    for _ in range(round(seconds * robots.rate_hz)):
        robots.tick(1)
        out += board.on_tick(robots.t_s)
    return out


def kick_frame(pulse_ms: float, mode: int, counter: int, charge: int = 1, clear: int = 0) -> bytes:
    raw = round(pulse_ms * 100)
    return bytes([raw & 0xFF, raw >> 8, mode | charge << 2 | clear << 3, counter])


def test_kicker_frames_are_these_bytes_and_cantools_decodes_them_by_name() -> None:
    proto = load_kicker_protocol(ProtocolParams())
    status = proto.encode(KickerStatus(398.5, 1, 1, 1, 7, 0x05, 42))
    assert (status.can_id, status.data) == (0x301, bytes.fromhex("aa 9b 07 07 05 2a"))
    assert kick_frame(10.0, 1, 7) == bytes.fromhex("E8030507")  # docs/field.md's cansend
    assert proto.encode(Kick(10.0, 1, 1, 0, 7)).data == bytes.fromhex("E8030507")
    db = cantools.database.load_string(default_dbc_text(), database_format="dbc")
    decoded = db.decode_message(0x300, kick_frame(5.0, 2, 9))
    assert decoded == {
        "PulseDuration": 5.0,
        "Mode": "Chip",
        "Charge": 1,
        "ClearErrors": 0,
        "Counter": 9,
    }
    assert db.get_message_by_frame_id(0x708).name == "Kicker_Heartbeat"
    assert db.decode_message(0x301, status.data)["CapVoltage"] == 398.5


def test_the_capacitor_charges_at_the_charger_power_and_status_and_heartbeat_keep_time() -> None:
    board, world = _board(ball_x=2.0, command_timeout_s=600.0)
    assert [f.can_id for f in board.boot(0.0)] == [0x708]
    frames = _run(board, world, 1.0)
    statuses = [f for f in frames if f.can_id == 0x301]
    beats = [f for f in frames if f.can_id == 0x708]
    assert len(statuses) == 100 and len(beats) == 10
    energy = 0.5 * PHYS.capacitance_f * board.voltage_v**2
    assert energy == pytest.approx(PHYS.charger_power_w * 1.0, rel=2e-3)
    last = board.proto.decode(statuses[-1])
    assert isinstance(last, KickerStatus)
    assert last.charging == 1 and last.ready == 1 and last.ball_detected == 0
    assert last.voltage_v == pytest.approx(board.voltage_v, abs=0.01)
    _run(board, world, 1.6)  # full after C V^2 / (2 P) = 2.5 s
    assert board.voltage_v == PHYS.max_voltage_v
    assert board.status().charging == 0


def test_a_kick_command_fires_the_pulse_into_the_ball_once_per_counter_value() -> None:
    board, world = _board()
    board.boot(0.0)
    _run(board, world, 0.9)
    board.handle(CanFrame(0x300, kick_frame(0.0, 0, 0)), 0.9)
    _run(board, world, 0.1)
    v0 = board.voltage_v
    assert board.status().ball_detected == 1
    board.handle(CanFrame(0x300, kick_frame(4.0, 1, 1)), 1.0)
    energy, after = pulse(PHYS, v0, 4e-3)
    speed = math.sqrt(2 * PHYS.efficiency * energy / 0.43)
    assert world.ball()["vx_mps"] == pytest.approx(speed, rel=1e-12)
    assert board.voltage_v == pytest.approx(after)
    board.handle(CanFrame(0x300, kick_frame(4.0, 1, 1)), 1.001)  # the same counter: a repeat
    assert board.kicks == 1 and board.counters["repeats"] == 1
    events = board.drain_events()
    assert [e.kind for e in events] == ["kick"] and "ball at" in events[0].detail
    assert [e.kind for e in world.drain_events()] == ["kick"]


def test_no_ball_on_the_plate_a_kick_still_empties_the_capacitor_but_nothing_moves() -> None:
    board, world = _board(ball_x=1.0)
    board.boot(0.0)
    _run(board, world, 1.0)
    v0 = board.voltage_v
    board.handle(CanFrame(0x300, kick_frame(8.0, 2, 0)), 1.0)
    tau = PHYS.coil_resistance_ohm * PHYS.capacitance_f
    assert board.kicks == 1
    assert board.voltage_v == pytest.approx(v0 * math.exp(-8e-3 / tau), rel=1e-12)
    assert world.ball()["vx_mps"] == 0.0 and world.ball()["vz_mps"] == 0.0
    assert "no ball" in board.drain_events()[0].detail


@pytest.mark.parametrize(
    ("data", "flag", "counter"),
    [
        (kick_frame(4.0, 1, 0)[:3], KickerError.BAD_FRAME, "rejected_wrong_dlc"),
        (bytes([0xFF, 0xFF, 1 | 4, 0]), KickerError.BAD_FRAME, "rejected_out_of_range"),
        (kick_frame(4.0, 1, 0), KickerError.NOT_READY, "rejected_not_ready"),
    ],
)
def test_bad_or_untimely_kick_commands_are_counted_and_flagged_and_nothing_fires(
    data: bytes, flag: KickerError, counter: str
) -> None:
    board, world = _board()
    board.boot(0.0)
    board.handle(CanFrame(0x300, data), 0.01)
    assert board.errors & flag and board.counters[counter] == 1
    assert board.kicks == 0 and world.ball()["vx_mps"] == 0.0
    assert board.status().errors == int(flag)
    board.handle(CanFrame(0x300, kick_frame(0.0, 0, 1, clear=1)), 0.02)
    assert board.errors == 0


def test_a_pulse_longer_than_the_board_allows_is_not_fired() -> None:
    proto = Protocol.kicker_from_dbc_text(
        default_dbc_text().replace('[0|10] "ms" Kicker', '[0|600] "ms" Kicker'),
        ProtocolParams(),
    )
    robots = Robots(RobotParams())
    world = World(robots, FieldParams(preset="msl"), BallParams(start_x_m=PLATE_X))
    board = KickerBoard(proto, DriveView(robots, 0), PHYS, KickerBoardParams(ready_voltage_v=0))
    board.boot(0.0)
    board.handle(CanFrame(0x300, kick_frame(20.0, 1, 0)), 0.01)
    assert board.errors == KickerError.PULSE_RANGE and board.kicks == 0
    assert world.ball()["vx_mps"] == 0.0


def test_a_counter_gap_is_flagged_and_the_newest_command_still_runs() -> None:
    board, world = _board(ball_x=2.0, ready_voltage_v=0.0)
    board.boot(0.0)
    board.handle(CanFrame(0x300, kick_frame(0.0, 0, 3)), 0.01)
    board.handle(CanFrame(0x300, kick_frame(1.0, 1, 6)), 0.02)
    assert board.errors == KickerError.COUNTER_GAP and board.kicks == 1
    assert board.counters["counter_gaps"] == 1


def test_without_commands_the_charger_stops_at_the_timeout() -> None:
    board, world = _board(ball_x=2.0, command_timeout_s=0.5)
    board.boot(0.0)
    _run(board, world, 1.0)
    assert board.errors == KickerError.TIMEOUT and not board.charge
    held = board.voltage_v
    assert 0.5 * PHYS.capacitance_f * held**2 == pytest.approx(PHYS.charger_power_w * 0.5, rel=0.01)
    _run(board, world, 0.5)
    assert board.voltage_v == held


def test_a_users_dbc_without_kicker_frames_has_no_board_and_half_a_kicker_is_an_error() -> None:
    from omnid.protocol.codec import DBC_EXAMPLE
    from omnid.schema import ParameterError

    none = Protocol.kicker_from_dbc_text(DBC_EXAMPLE, ProtocolParams())
    assert not none.supports(FrameKind.KICK)
    assert kicker_board(none, PHYS, KickerBoardParams()) is None
    text = default_dbc_text()
    half = Protocol.kicker_from_dbc_text(
        text.replace("Kicker_Heartbeat", "Other_Heartbeat"), ProtocolParams()
    )
    with pytest.raises(ParameterError, match="all three kicker messages or none"):
        kicker_board(half, PHYS, KickerBoardParams())
    full = load_kicker_protocol(ProtocolParams())
    assert kicker_board(full, PHYS, KickerBoardParams(on_bus=False)) is None
