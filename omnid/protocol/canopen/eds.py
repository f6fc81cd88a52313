"""Reading an EDS (CiA 306 electronic data sheet) into an object dictionary description.

Pure: takes the text of the file. Only what a server needs is kept: per entry the data type,
access, PDO mapping flag, limits and default (``$NODEID`` resolved for one node).
"""

from __future__ import annotations

import configparser
import enum
import re
from collections.abc import Iterator
from dataclasses import dataclass

from omnid.protocol.canopen.datatypes import (
    DataType,
    Value,
    is_variable_length,
    size_bytes,
    type_range,
)
from omnid.protocol.roles import ProtocolError


class EdsError(ProtocolError):
    """The EDS text cannot be read; names the section and what is wrong."""


class Access(enum.Enum):
    """EDS ``AccessType``."""

    RO = "ro"
    WO = "wo"
    RW = "rw"
    RWR = "rwr"  #: read/write, read in TPDOs
    RWW = "rww"  #: read/write, written by RPDOs
    CONST = "const"

    @property
    def readable(self) -> bool:
        """Whether an SDO upload may read it."""
        return self is not Access.WO

    @property
    def writable(self) -> bool:
        """Whether an SDO download may write it."""
        return self not in (Access.RO, Access.CONST)


class ObjectType(enum.IntEnum):
    """EDS ``ObjectType``."""

    VAR = 0x7
    ARRAY = 0x8
    RECORD = 0x9


@dataclass(frozen=True, slots=True)
class Entry:
    """One sub-entry (or a VAR object, subindex 0) of the object dictionary."""

    index: int
    subindex: int
    name: str
    data_type: DataType
    access: Access
    pdo_mappable: bool
    default: Value
    low: float | None = None
    high: float | None = None
    unit: str = ""

    @property
    def key(self) -> int:
        """``index << 8 | subindex``: the dictionary key of this entry."""
        return self.index << 8 | self.subindex

    @property
    def bits(self) -> int:
        """Length in a PDO mapping, bits (0 for variable-length types)."""
        if is_variable_length(self.data_type):
            return 0
        return 8 * size_bytes(self.data_type)


@dataclass(frozen=True, slots=True)
class ObjectDef:
    """One object (index) with its sub-entries, subindex 0 first."""

    index: int
    name: str
    object_type: ObjectType
    entries: tuple[Entry, ...]


class ObjectDictionary:
    """The objects of an EDS for one node ID; lookups by ``(index, subindex)``."""

    def __init__(self, objects: list[ObjectDef], device_name: str = "") -> None:
        self.objects: dict[int, ObjectDef] = {o.index: o for o in objects}
        self.entries: dict[int, Entry] = {e.key: e for o in objects for e in o.entries}
        self.device_name = device_name

    def entry(self, index: int, subindex: int) -> Entry | None:
        """The entry, or None."""
        return self.entries.get(index << 8 | subindex)

    def __iter__(self) -> Iterator[ObjectDef]:
        return iter(self.objects.values())

    @classmethod
    def from_eds_text(cls, text: str, node_id: int) -> ObjectDictionary:
        """Parse ``text`` (an EDS) with ``$NODEID`` = ``node_id``; raises :class:`EdsError`."""
        parser = configparser.ConfigParser(interpolation=None, strict=False)
        parser.optionxform = str  # type: ignore[assignment,method-assign]
        try:
            parser.read_string(text)
        except configparser.Error as exc:
            raise EdsError(f"not an EDS: {exc}") from None
        names = {s.lower(): s for s in parser.sections()}
        objects = []
        for list_name in ("MandatoryObjects", "OptionalObjects", "ManufacturerObjects"):
            section = names.get(list_name.lower())
            if section is None:
                continue
            for key, value in parser.items(section):
                if key.lower() == "supportedobjects":
                    continue
                index = _int(value, list_name)
                objects.append(_object(parser, names, index, node_id))
        device = names.get("deviceinfo")
        product = parser.get(device, "ProductName", fallback="") if device else ""
        return cls(objects, product)


_SUB_SECTION = "{index:X}sub{sub:X}"


def _object(
    parser: configparser.ConfigParser, names: dict[str, str], index: int, node_id: int
) -> ObjectDef:
    section = names.get(f"{index:x}")
    if section is None:
        raise EdsError(f"object 0x{index:04X} is listed but has no section [{index:X}]")
    otype = ObjectType(_int(parser.get(section, "ObjectType", fallback="0x7"), section))
    name = parser.get(section, "ParameterName", fallback=f"0x{index:04X}")
    if otype is ObjectType.VAR:
        return ObjectDef(index, name, otype, (_entry(parser, section, index, 0, node_id),))
    count = _int(parser.get(section, "SubNumber", fallback="0"), section)
    subs = []
    for sub in range(256):
        sub_section = names.get(_SUB_SECTION.format(index=index, sub=sub).lower())
        if sub_section is not None:
            subs.append(_entry(parser, sub_section, index, sub, node_id))
    if len(subs) != count:
        raise EdsError(f"[{section}] SubNumber={count} but {len(subs)} sub-sections")
    return ObjectDef(index, name, otype, tuple(subs))


def _entry(
    parser: configparser.ConfigParser, section: str, index: int, sub: int, node_id: int
) -> Entry:
    def get(key: str, fallback: str | None = None) -> str:
        value = parser.get(section, key, fallback=fallback)
        if value is None:
            raise EdsError(f"[{section}] has no {key}")
        return value.strip()

    try:
        dt = DataType(_int(get("DataType"), section))
        access = Access(get("AccessType").lower())
    except ValueError as exc:
        raise EdsError(f"[{section}]: {exc}") from None
    low = _limit(get("LowLimit", ""), section)
    high = _limit(get("HighLimit", ""), section)
    if not is_variable_length(dt):
        lo_t, hi_t = type_range(dt)
        low = lo_t if low is None else low
        high = hi_t if high is None else high
    return Entry(
        index=index,
        subindex=sub,
        name=get("ParameterName", f"0x{index:04X}sub{sub}"),
        data_type=dt,
        access=access,
        pdo_mappable=bool(_int(get("PDOMapping", "0"), section)),
        default=_value(dt, get("DefaultValue", ""), node_id, section),
        low=low,
        high=high,
        unit=get("Unit", ""),
    )


_TERM = re.compile(r"\s*\+\s*")


def _int(text: str, section: str) -> int:
    try:
        return int(text.strip(), 0)
    except ValueError:
        raise EdsError(f"[{section}]: {text!r} is not an integer") from None


def _limit(text: str, section: str) -> float | None:
    if not text:
        return None
    return float(text) if "." in text and not text.lower().startswith("0x") else _int(text, section)


def _value(dt: DataType, text: str, node_id: int, section: str) -> Value:
    """A default value: ``$NODEID`` terms are summed (``$NODEID+0x180``)."""
    if dt in (DataType.VISIBLE_STRING,):
        return text.encode("latin-1")
    if dt in (DataType.OCTET_STRING, DataType.DOMAIN):
        return bytes.fromhex(text)
    if not text:
        return 0.0 if dt is DataType.REAL32 else 0
    if dt is DataType.REAL32:
        return float(text)
    total = 0
    for term in _TERM.split(text):
        total += node_id if term.upper() == "$NODEID" else _int(term, section)
    return total
