"""Two CiA 402 robots in a child-process emulator, driven by a ``canopen`` master.

``omnid_emulator(process=True, profile="cia402", team=...)`` starts ``omnid run`` as a child
behind socketcand; robot a has node IDs 1-3, robot b 4-6 on one channel. The master
(tests/cia402/canopen_master.py, the library's ``BaseNode402``) knows only b: it starts b's
nodes, enables them in profile velocity, then steps the lockstep robot one SYNC at a time.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from omnid.testing.factory import EmulatorFactory

canopen = pytest.importorskip("canopen")

from tests.cia402.canopen_master import RADPS_TO_RPM, Master  # noqa: E402

B_IDS = (4, 5, 6)
TARGET_RPM = (600, -400, 300)


def test_child_team_of_cia402_robots_moves_only_the_mastered_robot(
    omnid_emulator: EmulatorFactory, new_channel: Callable[[], str], tmp_path: Path
) -> None:
    ch = new_channel()
    config = tmp_path / "team.toml"
    config.write_text("[team.robots.b]\ncia402.node_ids = [4, 5, 6]\n", encoding="utf-8")
    emu = omnid_emulator(process=True, profile="cia402", team=(f"a={ch}", f"b={ch}"), config=config)
    assert emu.bus_kwargs["interface"] == "socketcand"
    master = Master(emu.bus_kwargs, node_ids=B_IDS)
    try:
        master.enable("PROFILED VELOCITY")
        master.start_stepping(cycle_us=1000)
        master.set_rpm(list(TARGET_RPM))
        master.step(400)  # 0.4 s of robot time, one SYNC per millisecond
        a, b = emu.ground_truth(robot="a"), emu.ground_truth(robot="b")
        speeds = [w.motor_radps * RADPS_TO_RPM for w in b.wheels]
        assert speeds == pytest.approx(list(TARGET_RPM), rel=0.1), speeds  # one tick: loop chatter
        assert [w.state for w in b.wheels] == ["enabled"] * 3
        # a's drives were never started nor enabled: free wheels at rest at the origin
        assert all(w.motor_radps == 0.0 for w in a.wheels)
        assert (a.pose.x_m, a.pose.y_m, a.pose.heading_rad) == (0.0, 0.0, 0.0)
        # the library's view agrees with the ground truth: TPDO2 position actual counts as the
        # model's encoder does (within the one millisecond between a SYNC's TPDO and the query)
        positions, truth = master.positions(), [w.encoder_count for w in b.wheels]
        master.step(100)
        b = emu.ground_truth(robot="b")
        moved = [q - p for p, q in zip(positions, master.positions(), strict=True)]
        truth_moved = [w.encoder_count - c for w, c in zip(b.wheels, truth, strict=True)]
        assert all(abs(m) > 500 for m in moved), moved
        assert moved == pytest.approx(truth_moved, abs=30), (moved, truth_moved)
        counters = emu.counters()
        assert counters["syncs"] >= 500
        # b took the master's RPDOs, NMT and SDOs; a heard the NMT commands for other nodes
        assert counters["b.node.rx_rpdo"] >= 3 and counters["b.node.rx_sdo"] > 0
        assert counters.get("a.node.rx_rpdo", 0) == counters.get("a.node.rx_sdo", 0) == 0
        assert counters["a.node.nmt_other_node"] > 0
    finally:
        master.close()
