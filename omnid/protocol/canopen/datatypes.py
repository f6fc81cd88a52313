"""CiA 301 basic data types: codes, sizes, value ranges and byte codecs. Pure module."""

from __future__ import annotations

import enum
import math
import struct


class DataType(enum.IntEnum):
    """Data type codes of the object dictionary (EDS ``DataType``)."""

    BOOLEAN = 0x0001
    INTEGER8 = 0x0002
    INTEGER16 = 0x0003
    INTEGER32 = 0x0004
    UNSIGNED8 = 0x0005
    UNSIGNED16 = 0x0006
    UNSIGNED32 = 0x0007
    REAL32 = 0x0008
    VISIBLE_STRING = 0x0009
    OCTET_STRING = 0x000A
    DOMAIN = 0x000F
    INTEGER64 = 0x0015
    UNSIGNED64 = 0x001B


_STRUCTS: dict[DataType, struct.Struct] = {
    DataType.BOOLEAN: struct.Struct("<B"),
    DataType.INTEGER8: struct.Struct("<b"),
    DataType.INTEGER16: struct.Struct("<h"),
    DataType.INTEGER32: struct.Struct("<i"),
    DataType.UNSIGNED8: struct.Struct("<B"),
    DataType.UNSIGNED16: struct.Struct("<H"),
    DataType.UNSIGNED32: struct.Struct("<I"),
    DataType.REAL32: struct.Struct("<f"),
    DataType.INTEGER64: struct.Struct("<q"),
    DataType.UNSIGNED64: struct.Struct("<Q"),
}
_SIGNED = {DataType.INTEGER8, DataType.INTEGER16, DataType.INTEGER32, DataType.INTEGER64}
#: the signed and unsigned integer types (an int in range packs as it is)
INTEGER_TYPES = frozenset(
    _SIGNED | {DataType.UNSIGNED8, DataType.UNSIGNED16, DataType.UNSIGNED32, DataType.UNSIGNED64}
)

Value = int | float | bytes


def struct_of(dt: DataType) -> struct.Struct:
    """The little-endian struct of a fixed-size type (KeyError for strings and domains).

    >>> struct_of(DataType.INTEGER16).format, struct_of(DataType.REAL32).size
    ('<h', 4)
    """
    return _STRUCTS[dt]


def is_variable_length(dt: DataType) -> bool:
    """Strings and domains: any length; everything else has a fixed size."""
    return dt not in _STRUCTS


def size_bytes(dt: DataType) -> int:
    """Encoded size of a fixed-size type."""
    return struct_of(dt).size


def type_range(dt: DataType) -> tuple[float, float]:
    """The values a numeric type can hold (REAL32: +- the largest float32)."""
    if dt is DataType.REAL32:
        return (-3.4028234663852886e38, 3.4028234663852886e38)
    if dt is DataType.BOOLEAN:
        return (0, 1)
    bits = size_bytes(dt) * 8
    if dt in _SIGNED:
        return (-(1 << (bits - 1)), (1 << (bits - 1)) - 1)
    return (0, (1 << bits) - 1)


def encode(dt: DataType, value: Value) -> bytes:
    """Bytes of ``value`` (numbers saturate to the type's range; strings pass through).

    >>> encode(DataType.INTEGER16, -2).hex()
    'feff'
    >>> encode(DataType.UNSIGNED8, 300).hex()
    'ff'
    """
    if isinstance(value, bytes):
        return value
    s = struct_of(dt)
    if dt is DataType.REAL32:
        return s.pack(float(value))
    lo, hi = type_range(dt)
    if isinstance(value, float) and not math.isfinite(value):
        value = 0
    return s.pack(int(min(max(round(value), lo), hi)))


def decode(dt: DataType, data: bytes) -> Value:
    """The value of ``data`` (its length must match a fixed-size type).

    >>> decode(DataType.INTEGER32, bytes.fromhex("f4010000"))
    500
    """
    if dt not in _STRUCTS:
        return bytes(data)
    value: Value = struct_of(dt).unpack(data)[0]
    return value
