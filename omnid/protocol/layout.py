"""Raw signal access for one message, compiled once: a ``struct`` layout or shift/mask fields.

If every signal of a message is byte-aligned, 8/16/32/64 bits wide and of one byte order, a single
precompiled :class:`struct.Struct` reads and writes them. Otherwise each signal gets a precomputed
shift and mask on the payload read as one integer (little-endian signals from
``int.from_bytes(data, "little")``, big-endian/Motorola from ``"big"``). Pure module.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass

Raw = int | float
Reader = Callable[[bytes], Sequence[Raw]]
Writer = Callable[[Sequence[Raw]], bytes]

_INT_CODES = {8: "b", 16: "h", 32: "i", 64: "q"}
_FLOAT_CODES = {32: "f", 64: "d"}


@dataclass(frozen=True, slots=True)
class SignalSpec:
    """Bit placement of one signal, in cantools' convention (``start`` as in the DBC)."""

    name: str
    start: int
    length: int
    big_endian: bool
    signed: bool
    is_float: bool
    initial_raw: Raw = 0

    def bitstring_start(self) -> int:
        """Position of the signal's first bit in the message read MSB-first (big-endian only)."""
        return 8 * (self.start // 8) + (7 - self.start % 8)

    def occupied_bits(self) -> list[int]:
        """Bits used, numbered little-endian (bit i = byte i // 8, bit i % 8)."""
        if not self.big_endian:
            return list(range(self.start, self.start + self.length))
        p0 = self.bitstring_start()
        return [8 * (p // 8) + 7 - p % 8 for p in range(p0, p0 + self.length)]


def check_placement(specs: Sequence[SignalSpec], length_bytes: int) -> str | None:
    """A description of the first out-of-bounds or overlapping signal, or None if all fit."""
    used: dict[int, str] = {}
    for s in specs:
        for bit in s.occupied_bits():
            if not 0 <= bit < 8 * length_bytes:
                return f"signal {s.name} runs outside the {length_bytes}-byte payload"
            if bit in used:
                return f"signals {used[bit]} and {s.name} overlap at bit {bit}"
            used[bit] = s.name
    return None


def _struct_code(s: SignalSpec) -> str | None:
    if s.is_float:
        return _FLOAT_CODES.get(s.length)
    code = _INT_CODES.get(s.length)
    if code is None:
        return None
    return code if s.signed else code.upper()


def _byte_offset(s: SignalSpec) -> int | None:
    """First byte of a byte-aligned signal, or None if it is not byte-aligned."""
    if s.big_endian:
        return s.start // 8 if s.start % 8 == 7 else None
    return s.start // 8 if s.start % 8 == 0 else None


def _struct_layout(specs: Sequence[SignalSpec], length_bytes: int) -> tuple[str, list[int]] | None:
    """(struct format, order of specs in it) if one Struct can serve all signals, else None."""
    if not specs or len({s.big_endian for s in specs}) != 1:
        return None
    placed = []
    for i, s in enumerate(specs):
        code, offset = _struct_code(s), _byte_offset(s)
        if code is None or offset is None:
            return None
        placed.append((offset, i, code, s.length // 8))
    placed.sort()
    fmt, pos, order = ">" if specs[0].big_endian else "<", 0, []
    for offset, i, code, size in placed:
        if offset < pos:
            return None
        fmt += "x" * (offset - pos) + code
        pos = offset + size
        order.append(i)
    if pos > length_bytes:
        return None
    return fmt + "x" * (length_bytes - pos), order


class Layout:
    """Reads the raw values of ``specs`` (in that order) and writes a payload from them.

    ``fixed`` signals are part of the message but not read; they are written with their
    initial raw value. Bits covered by no signal are written as 0.
    """

    def __init__(
        self, specs: Sequence[SignalSpec], fixed: Sequence[SignalSpec], length_bytes: int
    ) -> None:
        problem = check_placement([*specs, *fixed], length_bytes)
        if problem:
            raise ValueError(problem)
        self.length_bytes = length_bytes
        self.uses_struct = False
        self.read: Reader
        self.write: Writer
        all_specs = [*specs, *fixed]
        layout = _struct_layout(all_specs, length_bytes)
        if layout is not None:
            self._compile_struct(len(specs), [s.initial_raw for s in fixed], *layout)
        else:
            self._compile_bits(specs, fixed)

    def _compile_struct(
        self, n_read: int, fixed_raw: list[Raw], fmt: str, order: list[int]
    ) -> None:
        st = struct.Struct(fmt)
        self.uses_struct = True
        # struct position of each read spec; template of packed values with fixed ones filled.
        where = [order.index(i) for i in range(n_read)]
        template: list[Raw] = [0] * len(order)
        for k, i in enumerate(order):
            if i >= n_read:
                template[k] = fixed_raw[i - n_read]
        unpack, pack = st.unpack, st.pack
        if where == list(range(n_read)) and n_read == len(order):
            self.read = unpack
            self.write = lambda raws: pack(*raws)
            return

        def read(data: bytes) -> Sequence[Raw]:
            t = unpack(data)
            return [t[k] for k in where]

        def write(raws: Sequence[Raw]) -> bytes:
            values = template.copy()
            for k, v in zip(where, raws, strict=True):
                values[k] = v
            return pack(*values)

        self.read, self.write = read, write

    def _compile_bits(self, specs: Sequence[SignalSpec], fixed: Sequence[SignalSpec]) -> None:
        """Generate straight-line shift/mask read and write functions for these signals."""
        n, nbits = self.length_bytes, 8 * self.length_bytes

        def shift_of(s: SignalSpec) -> int:
            return nbits - s.bitstring_start() - s.length if s.big_endian else s.start

        fixed_bits = {False: 0, True: 0}
        for s in fixed:
            fcode = _FLOAT_CODES.get(s.length) if s.is_float else None
            fixed_bits[s.big_endian] |= _raw_to_bits(s.initial_raw, s.length, fcode) << shift_of(s)
        read = ["def read(data):"]
        for big in (False, True):
            if any(s.big_endian is big for s in specs):
                order = "big" if big else "little"
                read.append(f"    {order[0]}e = from_bytes(data, '{order}')")
        write = ["def write(raws):", f"    le, be = {fixed_bits[False]}, {fixed_bits[True]}"]
        names = [f"r{i}" for i in range(len(specs))]
        if names:
            write.append(f"    {', '.join(names)}, = raws")
        for i, s in enumerate(specs):
            src, shift, mask = ("be" if s.big_endian else "le"), shift_of(s), (1 << s.length) - 1
            fcode = _FLOAT_CODES.get(s.length) if s.is_float else None
            read.append(f"    r{i} = ({src} >> {shift}) & {mask}")
            if fcode:
                read.append(f"    r{i} = bits_to_float(r{i}, '{fcode}')")
                write.append(f"    {src} |= float_to_bits(r{i}, '{fcode}') << {shift}")
                continue
            if s.signed:
                read.append(f"    r{i} -= (r{i} >> {s.length - 1}) << {s.length}")
            write.append(f"    {src} |= (int(r{i}) & {mask}) << {shift}")
        read.append(f"    return ({''.join(x + ', ' for x in names)})")
        write.append(
            f"    return (le | from_bytes(be.to_bytes({n}, 'big'), 'little'))"
            f".to_bytes({n}, 'little')"
        )
        scope: dict[str, object] = {
            "from_bytes": int.from_bytes,
            "bits_to_float": _bits_to_float,
            "float_to_bits": _float_to_bits,
        }
        exec("\n".join(read) + "\n\n" + "\n".join(write) + "\n", scope)  # noqa: S102
        self.read = scope["read"]  # type: ignore[assignment]
        self.write = scope["write"]  # type: ignore[assignment]


def _bits_to_float(bits: int, fcode: str) -> float:
    return struct.unpack("<" + fcode, bits.to_bytes(struct.calcsize(fcode), "little"))[0]


def _float_to_bits(value: float, fcode: str) -> int:
    return int.from_bytes(struct.pack("<" + fcode, value), "little")


def _raw_to_bits(raw: Raw, length: int, fcode: str | None) -> int:
    """The unsigned bit pattern of a raw value (two's complement for negative ints)."""
    if fcode is not None:
        return int.from_bytes(struct.pack("<" + fcode, raw), "little")
    return int(raw) & ((1 << length) - 1)
