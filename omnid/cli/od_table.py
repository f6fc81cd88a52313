"""The object dictionary as a Markdown table (``omnid cia402 objects``, docs/cia402.md)."""

from __future__ import annotations

from omnid.protocol.canopen.datatypes import DataType
from omnid.protocol.canopen.eds import Entry, ObjectDictionary

_TYPE_NAMES = {
    DataType.BOOLEAN: "BOOL",
    DataType.INTEGER8: "INT8",
    DataType.INTEGER16: "INT16",
    DataType.INTEGER32: "INT32",
    DataType.UNSIGNED8: "UINT8",
    DataType.UNSIGNED16: "UINT16",
    DataType.UNSIGNED32: "UINT32",
    DataType.REAL32: "REAL32",
    DataType.VISIBLE_STRING: "STRING",
    DataType.OCTET_STRING: "OCTETS",
    DataType.DOMAIN: "DOMAIN",
    DataType.INTEGER64: "INT64",
    DataType.UNSIGNED64: "UINT64",
}


def _default(entry: Entry, node_dependent: bool) -> str:
    value = entry.default
    if isinstance(value, bytes):
        return f'"{value.decode("latin-1")}"'
    if isinstance(value, float):
        return f"{value:g}"
    text = f"0x{value:X}" if value > 9 and entry.data_type == DataType.UNSIGNED32 else str(value)
    return f"{text} (node 1)" if node_dependent else text


def markdown_table(od: ObjectDictionary, od_other_node: ObjectDictionary) -> str:
    """One row per entry: index:sub, name, type, access, PDO, default, unit.

    ``od_other_node`` is the same EDS for another node ID: defaults that differ depend on it.
    """
    rows = [
        "| index:sub | name | type | access | PDO | default | unit |",
        "|---|---|---|---|---|---|---|",
    ]
    for obj in od:
        for e in obj.entries:
            other = od_other_node.entry(e.index, e.subindex)
            relative = other is not None and other.default != e.default
            name = e.name if len(obj.entries) == 1 else f"{obj.name}: {e.name}"
            rows.append(
                f"| 0x{e.index:04X}:{e.subindex} | {name} | {_TYPE_NAMES[e.data_type]} | "
                f"{e.access.value} | {'yes' if e.pdo_mappable else ''} | "
                f"{_default(e, relative)} | {e.unit} |"
            )
    return "\n".join(rows) + "\n"
