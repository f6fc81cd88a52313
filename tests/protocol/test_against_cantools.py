"""The compiled codec agrees with cantools' generic encode/decode (hypothesis, signal ranges)."""

from __future__ import annotations

import math
import struct
from typing import Any

import cantools
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from omnid.protocol import CanFrame, Protocol, Rejected, RejectReason, default_dbc_text
from omnid.protocol.compile import Entry

from .conftest import DATA, acme_params

DEFAULT = Protocol.from_dbc_text(default_dbc_text())
ACME = Protocol.from_params(acme_params(), (DATA / "acme.dbc").read_text(), "acme.dbc")
DBS: dict[int, Any] = {
    id(DEFAULT): cantools.database.load_string(default_dbc_text()),
    id(ACME): cantools.database.load_file(DATA / "acme.dbc"),
}
#: acme's units differ from the typed frames': rad/s -> rpm, mA -> A
FACTORS = {"Speed": 30 / math.pi, "Current": 1e-3}
CASES = [(p, e) for p in (DEFAULT, ACME) for e in p.entries]
IDS = [f"{'acme' if p is ACME else 'omnid'}-{e.message}" for p, e in CASES]
SETTINGS = settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def _raw_range(sig: Any) -> tuple[int, int]:
    lo, hi = (
        (-(1 << sig.length - 1), (1 << sig.length - 1) - 1)
        if sig.is_signed
        else (0, (1 << sig.length) - 1)
    )
    if sig.minimum is not None and not sig.minimum == sig.maximum == 0:
        lo = max(lo, math.ceil(round((sig.minimum - sig.offset) / sig.scale, 6)))
        hi = min(hi, math.floor(round((sig.maximum - sig.offset) / sig.scale, 6)))
    return lo, hi


def _raw_strategy(sig: Any) -> st.SearchStrategy[Any]:
    if sig.is_float:
        return st.floats(width=32, allow_nan=False)
    return st.integers(*_raw_range(sig))


def _typed_value(frame: Any, entry: Entry, i: int) -> Any:
    f = entry.fields[i]
    value = getattr(frame, f.attr)
    return value[f.slot] if f.slot >= 0 else value


def _factor(proto: Protocol, signal: str) -> float:
    return FACTORS.get(signal, 1.0) if proto is ACME else 1.0


def _assert_agree(proto: Protocol, entry: Entry, mine: Any, theirs: dict[str, Any]) -> None:
    for i, name in enumerate(entry.signals):
        expected = theirs[name] * _factor(proto, name)
        got = _typed_value(mine, entry, i)
        if entry.fields[i].is_int:
            assert type(got) is int and got == expected, name
        elif math.isnan(expected):
            assert math.isnan(got), name
        else:
            assert math.isclose(got, expected, rel_tol=1e-12, abs_tol=1e-12), (name, got, expected)


@pytest.mark.parametrize(("proto", "entry"), CASES, ids=IDS)
@SETTINGS
@given(data=st.data())
def test_in_range_payloads_decode_like_cantools_and_round_trip(
    proto: Protocol, entry: Entry, data: st.DataObject
) -> None:
    message = DBS[id(proto)].get_message_by_name(entry.message)
    raws = {s.name: data.draw(_raw_strategy(s), label=s.name) for s in message.signals}
    payload = message.encode(raws, scaling=False, strict=False, padding=False)
    mine = proto.decode(CanFrame(entry.frame_id, payload))
    assert not isinstance(mine, Rejected), (raws, mine)
    _assert_agree(proto, entry, mine, message.decode(payload, decode_choices=False))
    assert proto.encode(mine).data == payload  # type: ignore[arg-type]


def _in_range(sig: Any, phys: float) -> bool:
    if sig.is_float or sig.minimum is None or sig.minimum == sig.maximum == 0:
        return True
    tol = 1e-9 * max(1.0, abs(sig.scale))
    return sig.minimum - tol <= phys <= sig.maximum + tol


@pytest.mark.parametrize(("proto", "entry"), CASES, ids=IDS)
@SETTINGS
@given(data=st.data())
def test_random_payloads_agree_with_cantools(
    proto: Protocol, entry: Entry, data: st.DataObject
) -> None:
    message = DBS[id(proto)].get_message_by_name(entry.message)
    payload = data.draw(st.binary(min_size=message.length, max_size=message.length))
    theirs = message.decode(payload, decode_choices=False)
    mine = proto.decode(CanFrame(entry.frame_id, payload))
    if all(_in_range(s, theirs[s.name]) for s in message.signals):
        _assert_agree(proto, entry, mine, theirs)
    else:
        assert mine == Rejected(RejectReason.OUT_OF_RANGE, entry.node, entry.kind)


def test_float_values_round_trip_bit_exactly() -> None:
    entry = next(e for e in DEFAULT.entries if e.message == "MC2_Response")
    for value in (0.1, -1e-30, 3.4e38, math.inf, -0.0):
        payload = bytes.fromhex("43010000") + struct.pack("<f", value)
        mine = DEFAULT.decode(CanFrame(entry.frame_id, payload))
        assert DEFAULT.encode(mine).data == payload  # type: ignore[arg-type]
