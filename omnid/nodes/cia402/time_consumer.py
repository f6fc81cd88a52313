"""The TIME consumer of one node (CiA 301): 0x1012 (bit 31: consumed) and the last TIME kept.

A TIME of day message received while 0x1012 marks this node a consumer is kept in the
manufacturer object 0x2100: sub 1 milliseconds after midnight, sub 2 days since 1984-01-01.
"""

from __future__ import annotations

from collections.abc import Callable

from omnid.nodes.cia402.objects import reject_29_bit
from omnid.nodes.cia402.store import ObjectStore
from omnid.protocol.canopen.datatypes import Value
from omnid.protocol.canopen.time_of_day import TIME_CONSUMER, TimeOfDay

TIME_COB_ID = 0x1012
TIME_RECEIVED = 0x2100  #: manufacturer: the last TIME_OF_DAY consumed (sub 1 ms, sub 2 days)


def time_cob_id(store: ObjectStore) -> int | None:
    """COB-ID of TIME when the node consumes it (0x1012 bit 31), else None."""
    value = store.get_int(TIME_COB_ID)
    return value & 0x7FF if value & TIME_CONSUMER else None


def wire_time(store: ObjectStore, bump_comm: Callable[[], None]) -> None:
    """Check writes of 0x1012 (no 29-bit ID); each accepted one re-routes (``bump_comm``)."""

    def written(value: Value) -> None:
        reject_29_bit(value)
        store.put(TIME_COB_ID, 0, value)
        bump_comm()

    store.on_write(TIME_COB_ID, 0, written)


def consume_time(store: ObjectStore, data: bytes) -> bool:
    """A TIME message kept in 0x2100; False when ``data`` is not one (6 bytes)."""
    value = TimeOfDay.unpack(data)
    if value is None:
        return False
    store.put(TIME_RECEIVED, 1, value.ms)
    store.put(TIME_RECEIVED, 2, value.days)
    return True
