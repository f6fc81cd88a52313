"""``cia402.state_dir``: 0x1010 saved values and the LSS node-ID survive a daemon restart (a new
bank), one JSON file per bus channel and node; 0x1011 "load" clears the saved values."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from omnid.nodes import DriveView, FirmwareParams
from omnid.nodes.cia402 import Cia402Bank, Cia402Params
from omnid.nodes.cia402.state_file import StateFileError
from omnid.physics import RobotParams
from omnid.protocol.files import cia402_eds_text
from tests.cia402.cia402_rig import Rig, h

SAVE = "23 10 10 01 73 61 76 65"  # "save"
LOAD = "23 11 10 01 6C 6F 61 64"  # "load"


def rig_in(state_dir: Path) -> Rig:
    rig = Rig(params=Cia402Params(state_dir=str(state_dir)))
    robot = RobotParams()
    rig.bank = Cia402Bank(
        rig.params, DriveView(rig.robots, 0), FirmwareParams(), robot.controller,
        cia402_eds_text(), channel="vcan7",
    )  # fmt: skip
    rig.boot()
    return rig


def test_saved_values_survive_a_restart_and_load_clears_them(tmp_path: Path) -> None:
    rig = rig_in(tmp_path)
    assert rig.sdo(1, "2B 17 10 00 FA 00 00 00") == h("60 17 10 00 00 00 00 00")  # 250 ms
    assert rig.sdo(1, SAVE) == h("60 10 10 01 00 00 00 00")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["vcan7-node1.json"]  # no temp left
    data = json.loads((tmp_path / "vcan7-node1.json").read_text())
    assert data["saved"]["1017sub0"] == 250 and data["node_id"] is None
    again = rig_in(tmp_path)  # a new daemon: the saved value is back at boot
    assert again.sdo(1, "40 17 10 00 00 00 00 00") == h("4B 17 10 00 FA 00 00 00")
    assert again.sdo(2, "40 17 10 00 00 00 00 00") == h("4B 17 10 00 64 00 00 00")
    assert again.sdo(1, LOAD) == h("60 11 10 01 00 00 00 00")
    assert json.loads((tmp_path / "vcan7-node1.json").read_text())["saved"] == {}
    third = rig_in(tmp_path)
    assert third.sdo(1, "40 17 10 00 00 00 00 00") == h("4B 17 10 00 64 00 00 00")


def test_an_lss_stored_node_id_survives_a_restart(tmp_path: Path) -> None:
    rig = rig_in(tmp_path)
    for frame in ("40 00 00 00 00", "41 02 04 00 00", "42 00 00 01 00", "43 03 00 00 00"):
        rig.send(0x7E5, frame + " 00 00 00")
    assert rig.send(0x7E5, "11 21 00 00 00 00 00 00") == [(0x7E4, h("11 00 00 00 00 00 00 00"))]
    assert rig.send(0x7E5, "17 00 00 00 00 00 00 00") == [(0x7E4, h("17 00 00 00 00 00 00 00"))]
    again = rig_in(tmp_path)
    assert again.log[:3] == [(0x701, h("00")), (0x702, h("00")), (0x721, h("00"))]
    assert again.sdo(0x21, "40 18 10 04 00 00 00 00") == h("43 18 10 04 03 00 00 00")


def test_a_broken_state_file_is_a_clear_error(tmp_path: Path) -> None:
    (tmp_path / "vcan7-node2.json").write_text("{not json")
    with pytest.raises(StateFileError, match="vcan7-node2.json: cannot read"):
        rig_in(tmp_path)


def test_no_state_dir_no_files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    rig = Rig()
    rig.boot()
    assert rig.sdo(1, SAVE) == h("60 10 10 01 00 00 00 00")
    assert list(tmp_path.iterdir()) == []
