"""Two robots on one field in one ``omnid run`` on real kernel buses (docs/field.md).

Robot a (vcan0) kicks the ball into the +x goal through its kicker board (``cansend`` on its
bus), then drives into robot b (vcan1): b moves (its ground truth over zenoh) and b's free
wheels turn (its feedback frames on vcan1).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from omnid.protocol import CanFrame, Feedback, Protocol
from omnid.protocol.files import default_dbc_text
from omnid.testing.child import free_port
from tests.vcan.conftest import TIME_SCALE, _require, wait_for_feedback, wall_s
from tests.vcan.vcan_harness import Candump, Daemon, cansend, command

pytestmark = pytest.mark.vcan

WORLD = """
[field]
preset = "msl"
[ball]
start_x_m = 8.362
[team.robots.a]
channel = "vcan0"
robot.start_x_m = 8.0
[team.robots.b]
channel = "vcan1"
robot.start_x_m = 8.0
robot.start_y_m = 0.8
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
    return f"300#{raw & 0xFF:02X}{raw >> 8:02X}{mode | 4:02X}{counter:02X}"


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
    # charge: a command with Charge = 1 every 0.05 s simulated, until 200 V (0.63 s at 150 W)
    counter = 0
    end = time.monotonic() + wall_s(0.9)
    while time.monotonic() < end:
        cansend(ifaces[0], _kicker(counter))
        counter += 1
        time.sleep(wall_s(0.05))
    cansend(ifaces[0], _kicker(counter, 10.0, 1))  # a flat kick, 10 ms
    deadline = time.monotonic() + wall_s(1.5)
    while time.monotonic() < deadline and "goal in the +x goal" not in proc.log_text():
        time.sleep(0.5)
    log = proc.log_text()
    assert "a kicks the ball at" in log, log[-3000:]
    assert log.count("world: goal in the +x goal") == 1, log[-3000:]
    # a drives along its +y, towards b
    before = _world(endpoint, "b")["robots"]["b"]
    counter = 0
    end = time.monotonic() + wall_s(1.5)
    while time.monotonic() < end:
        for node, rpm in ((1, 750.0), (2, 750.0), (3, -1500.0)):  # pure +y, 1.3 m/s
            cansend(ifaces[0], command(node, rpm, 1, counter))
        counter = (counter + 1) % 256
        time.sleep(wall_s(0.02))
    after = _world(endpoint, "b")["robots"]["b"]
    assert proc.alive(), proc.log_text()[-3000:]
    moved = ((after["x_m"] - before["x_m"]) ** 2 + (after["y_m"] - before["y_m"]) ** 2) ** 0.5
    assert moved > 0.05, (before, after)
    proto = Protocol.from_dbc_text(default_dbc_text())
    speeds = [
        decoded.actual_speed_rpm
        for f in dumps[1].frames()
        if f.can_id in (0x181, 0x182, 0x183)
        and isinstance(decoded := proto.decode(CanFrame(f.can_id, f.data)), Feedback)
    ]
    assert max(abs(v) for v in speeds) > 50.0  # b's wheels roll as it is pushed
