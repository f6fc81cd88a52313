"""``omnid run --socketcand`` in front of a real vcan0: a python-can socketcand client in another
process, over TCP, drives node 1, and candump on vcan0 shows the client's frames."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from collections.abc import Callable

import pytest

from tests.vcan.conftest import Robot, wall_s
from tests.vcan.vcan_harness import wait_until

pytestmark = pytest.mark.vcan

#: the client: 3 s of commands to node 1 every 50 ms plus one 0x123 frame; counts what it reads
CLIENT = """
import json, logging, struct, sys, time
import can
logging.getLogger("can").setLevel(logging.ERROR)
port, seconds = int(sys.argv[1]), float(sys.argv[2])
ids, speeds = {}, []
with can.Bus(interface="socketcand", host="127.0.0.1", port=port, channel="vcan0") as bus:
    bus.send(can.Message(arbitration_id=0x123, data=b"\\x01\\xf1", is_extended_id=False))
    end = time.monotonic() + seconds
    counter = 0
    while time.monotonic() < end:
        data = struct.pack("<iBBxx", 10000, 1, counter % 256)
        bus.send(can.Message(arbitration_id=0x201, data=data, is_extended_id=False))
        counter += 1
        stop = time.monotonic() + 0.05
        while (left := stop - time.monotonic()) > 0:
            msg = bus.recv(left)
            if msg is not None:
                ids[msg.arbitration_id] = ids.get(msg.arbitration_id, 0) + 1
                if msg.arbitration_id == 0x181:
                    speeds.append(struct.unpack("<ihh", bytes(msg.data))[1])
print(json.dumps({"ids": ids, "speeds": speeds[-20:], "commands": counter}))
"""


def test_socketcand_client_over_tcp_reaches_vcan0(robot: Callable[..., Robot]) -> None:
    r = robot("vcan0", "--socketcand", "127.0.0.1:0")
    found: list[int] = []

    def bound() -> bool:
        m = re.search(r"serving channel vcan0 on 127\.0\.0\.1:(\d+)", r.proc.log_text())
        if m:
            found.append(int(m.group(1)))
        return bool(m)

    assert wait_until(bound, 60), r.proc.log_text()
    seconds = max(3.0, wall_s(1.0))  # at least 1 simulated second of driving
    out = subprocess.run(
        [sys.executable, "-c", CLIENT, str(found[0]), str(seconds)],
        capture_output=True,
        text=True,
        timeout=seconds + 120,
    )
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    frames = r.dump.frames()
    rc, _ = r.proc.terminate()
    assert rc == 0, r.proc.log_text()
    # candump on vcan0 saw the client's frames
    mine = [f for f in frames if f.can_id == 0x123]
    assert len(mine) == 1 and mine[0].data == b"\x01\xf1"
    commands = [f for f in frames if f.can_id == 0x201]
    assert len(commands) == summary["commands"]
    # the client read the daemon's frames back over TCP, and node 1 drove
    assert {"385", "641", "1793"} <= set(summary["ids"])  # 0x181, 0x281, 0x701
    assert summary["speeds"] and min(summary["speeds"]) > 500
    assert "frames_from_clients=" in r.proc.log_text()
