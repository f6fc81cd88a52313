"""Two robots on one field in one ``omnid run`` on real kernel buses (docs/field.md).

Robot a (vcan0) kicks the ball into the +x goal through its kicker board (``cansend`` on its
bus), then backs into robot b (vcan1): b moves (its ground truth over zenoh) and b's free
wheels turn (its feedback frames on vcan1). The emulated VM runs this daemon (two robots,
a world, zenoh) far slower than real time, so each step waits for its outcome, not a clock.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from omnid.protocol import CanFrame, Feedback, Protocol
from omnid.protocol.files import default_dbc_text, load_kicker_protocol
from omnid.protocol.frames import KickerStatus
from omnid.protocol.roles import ProtocolParams
from omnid.testing.child import free_port
from tests.vcan.conftest import _require, wait_for_feedback
from tests.vcan.vcan_harness import Candump, Daemon, cansend, command

pytestmark = pytest.mark.vcan

#: simulated seconds per wall second: slow enough for this daemon in the emulated VM
TIME_SCALE = 0.05
#: wall-time bound of each step
STEP_TIMEOUT_S = 300.0
WORLD = """
[field]
preset = "msl"
[ball]
start_x_m = 8.362
[telemetry]
state_rate_hz = 10.0
[team.robots.a]
channel = "vcan0"
robot.start_x_m = 8.0
[team.robots.b]
channel = "vcan1"
robot.start_x_m = 7.2
"""


def _world(endpoint: str, robot: str) -> dict:
    import zenoh

    config = zenoh.Config()
    config.insert_json5("connect/endpoints", json.dumps([endpoint]))
    config.insert_json5("scouting/multicast/enabled", "false")
    with zenoh.open(config) as session:
        for _ in range(20):
            for reply in session.get(f"omnid/{robot}/world", timeout=30.0):
                if reply.ok is not None:
                    return json.loads(reply.ok.payload.to_bytes())
            time.sleep(1.0)
    raise AssertionError(f"no answer to omnid/{robot}/world")


def _kicker(counter: int, pulse_ms: float = 0.0, mode: int = 0) -> str:
    raw = round(pulse_ms * 100)
    return f"300#{raw & 0xFF:02X}{raw >> 8:02X}{mode | 4:02X}{counter % 256:02X}"


def _last_status(dump: Candump) -> KickerStatus | None:
    proto = load_kicker_protocol(ProtocolParams())
    for f in reversed(dump.frames()):
        if f.can_id == 0x301:
            status = proto.decode(CanFrame(f.can_id, f.data))
            return status if isinstance(status, KickerStatus) else None
    return None


def test_vcan_a_kick_on_robot_a_s_bus_scores_and_a_pushes_b_whose_wheels_turn(
    tmp_path: Path,
    capture: Callable[[str], Candump],
    daemon: Callable[..., Daemon],
) -> None:
    ifaces = [_require("vcan0"), _require("vcan1")]
    dumps = [capture(iface) for iface in ifaces]
    config = tmp_path / "world.toml"
    config.write_text(WORLD, encoding="utf-8")
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    proc = daemon(
        ifaces[0],
        "--config",
        str(config),
        "--time-scale",
        f"{TIME_SCALE:g}",
        "--zenoh-listen",
        endpoint,
    )
    for dump in dumps:
        wait_for_feedback(dump, proc)
    # charge: keep the charger on (a command every 0.5 s wall) until the board reports Ready
    counter = 0
    deadline = time.monotonic() + STEP_TIMEOUT_S
    while time.monotonic() < deadline:
        status = _last_status(dumps[0])
        if status is not None and status.ready and status.ball_detected:
            break
        cansend(ifaces[0], _kicker(counter))
        counter += 1
        time.sleep(0.5)
    assert status is not None and status.ready, (status, proc.log_text()[-2000:])
    cansend(ifaces[0], _kicker(counter, 10.0, 1))  # a flat kick, 10 ms
    deadline = time.monotonic() + STEP_TIMEOUT_S
    while time.monotonic() < deadline and "goal in the +x goal" not in proc.log_text():
        time.sleep(0.5)
    log = proc.log_text()
    assert "a kicks the ball at" in log, log[-3000:]
    assert log.count("world: goal in the +x goal") == 1, log[-3000:]
    # a backs along -x at 1.5 m/s (wheels 1488.6, -1488.6, 0 rpm) into b, 0.3 m behind it
    # (sideways the paper robot turns away on its uneven wheel loads and misses b)
    before = _world(endpoint, "b")["robots"]["b"]
    moved, counter = 0.0, 0
    deadline = time.monotonic() + STEP_TIMEOUT_S
    next_look = time.monotonic() + 10.0
    while time.monotonic() < deadline and moved <= 0.05:
        for node, rpm in ((1, 1488.6), (2, -1488.6), (3, 0.0)):
            cansend(ifaces[0], command(node, rpm, 1, counter))
        counter = (counter + 1) % 256
        time.sleep(0.2)  # 10 ms simulated at x0.05: well inside the 100 ms command timeout
        if time.monotonic() > next_look:
            after = _world(endpoint, "b")["robots"]["b"]
            moved = (
                (after["x_m"] - before["x_m"]) ** 2 + (after["y_m"] - before["y_m"]) ** 2
            ) ** 0.5
            next_look = time.monotonic() + 10.0
    assert proc.alive(), proc.log_text()[-3000:]
    assert moved > 0.05, (before, proc.log_text()[-2000:])
    proto = Protocol.from_dbc_text(default_dbc_text())
    speeds = [
        decoded.actual_speed_rpm
        for f in dumps[1].frames()
        if f.can_id in (0x181, 0x182, 0x183)
        and isinstance(decoded := proto.decode(CanFrame(f.can_id, f.data)), Feedback)
    ]
    assert max(abs(v) for v in speeds) > 50.0  # b's wheels roll as it is pushed
