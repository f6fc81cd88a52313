"""The shipped EDS: one source of truth, read alike by omnid and by the canopen library."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from omnid.cli import main
from omnid.config import ConfigError, load_config
from omnid.nodes.cia402 import Cia402Params
from omnid.protocol.canopen import Access, DataType, EdsError, ObjectDictionary
from omnid.protocol.files import cia402_eds_text

PACKAGE = Path(__file__).parents[2] / "omnid" / "protocol" / "canopen"
FORBIDDEN = {"can", "zenoh", "asyncio", "logging", "time", "socket", "threading", "os", "canopen"}


def test_protocol_canopen_is_pure() -> None:
    for path in sorted(PACKAGE.glob("*.py")):
        tree = ast.parse(path.read_text())
        names = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module.split(".")[0])
            elif isinstance(node, ast.Call) and getattr(node.func, "attr", "") in (
                "read_text",
                "open",
            ):
                raise AssertionError(f"{path.name} reads a file")
        assert not names & FORBIDDEN, path.name


def test_omnid_and_the_canopen_library_read_the_same_dictionary() -> None:
    canopen = pytest.importorskip("canopen")
    text = cia402_eds_text()
    ours = ObjectDictionary.from_eds_text(text, 5)
    theirs = canopen.import_od(str(Path(__file__).parents[2] / "omnid/protocol/cia402.eds"), 5)
    seen = 0
    for obj in theirs.values():
        variables = [obj] if isinstance(obj, canopen.objectdictionary.ODVariable) else obj.values()
        for var in variables:
            entry = ours.entry(var.index, var.subindex)
            assert entry is not None, (hex(var.index), var.subindex)
            assert int(entry.data_type) == var.data_type
            assert entry.access.value == var.access_type
            assert entry.pdo_mappable == var.pdo_mappable
            default = entry.default
            if entry.data_type is DataType.VISIBLE_STRING:  # canopen: str; OCTET/DOMAIN: bytes
                assert isinstance(default, bytes)
                default = default.decode()
            assert default == var.default, (hex(var.index), var.subindex)
            seen += 1
    assert seen == len(ours.entries)


def test_node_id_dependent_defaults() -> None:
    od = ObjectDictionary.from_eds_text(cia402_eds_text(), 0x21)
    assert od.entry(0x1014, 0).default == 0xA1  # type: ignore[union-attr]
    assert od.entry(0x1800, 1).default == 0x4000_01A1  # type: ignore[union-attr]
    assert od.entry(0x1401, 1).default == 0x8000_0321  # type: ignore[union-attr]
    assert od.entry(0x6041, 0).access is Access.RO  # type: ignore[union-attr]
    assert od.entry(0x60FF, 0).data_type is DataType.INTEGER32  # type: ignore[union-attr]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("not an ini", "not an EDS"),
        ("[OptionalObjects]\n1=0x1000\n", "no section"),
        ("[OptionalObjects]\n1=0x1000\n[1000]\nObjectType=0x7\nDataType=0x0099\n", "1000"),
        ("[OptionalObjects]\n1=zz\n", "not an integer"),
    ],
)
def test_bad_eds_text_is_a_clear_error(text: str, message: str) -> None:
    with pytest.raises(EdsError, match=message):
        ObjectDictionary.from_eds_text(text, 1)


def test_cli_prints_the_eds_and_its_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["cia402", "eds"]) == 0
    assert capsys.readouterr().out == cia402_eds_text()
    assert main(["cia402", "objects"]) == 0
    table = capsys.readouterr().out
    assert "| 0x6041:0 | Statusword | UINT16 | ro | yes | 0 |  |" in table
    assert "| 0x1800:1 | TPDO1 communication parameter: COB-ID used by TPDO | UINT32 | rw " in table
    assert "0x40000181 (node 1)" in table


def test_docs_table_is_the_generated_one(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["cia402", "objects"]) == 0
    table = capsys.readouterr().out
    doc = (Path(__file__).parents[2] / "docs" / "cia402.md").read_text()
    assert table in doc, "docs/cia402.md: paste the output of `omnid cia402 objects`"


def test_config_section() -> None:
    cfg = load_config(
        preset=None, files=[], env={}, sets=['protocol.profile="cia402"', "cia402.node_ids=[4,5,6]"]
    )
    assert tuple(cfg.build(Cia402Params).node_ids) == (4, 5, 6)
    for bad in ("[1, 1, 2]", "[0, 1, 2]", "[1, 2]", "[1.5, 2, 3]"):
        with pytest.raises(ConfigError, match="cia402.node_ids"):
            load_config(preset=None, files=[], env={}, sets=[f"cia402.node_ids={bad}"])
    with pytest.raises(ConfigError, match="protocol.profile"):
        load_config(preset=None, files=[], env={}, sets=['protocol.profile="canopen"'])
