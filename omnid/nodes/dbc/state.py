"""Firmware state machine and error flags of one emulated motor controller.

``NodeState`` (BOOT 0, DISABLED 1, ENABLED 2, FAULT 3) and ``ErrorFlag`` are the protocol's
enums, so the values on the bus and in the firmware have one definition.

The state only changes through :func:`next_state`, a lookup in :data:`TRANSITIONS`; a pair
(state, event) that is not in the table leaves the state unchanged, so an illegal transition
cannot happen.
"""

from __future__ import annotations

import enum

from omnid.protocol.frames import ErrorFlag
from omnid.protocol.frames import State as NodeState

__all__ = [
    "LATCHED_FLAGS",
    "TRANSITIONS",
    "ErrorFlag",
    "NodeEvent",
    "NodeState",
    "next_state",
]


class NodeEvent(enum.Enum):
    """What can happen to a node; the input of the transition table."""

    BOOTED = "booted"  #: boot heartbeat sent
    ENABLE = "enable"  #: valid command with mode 1 (speed) or 2 (brake)
    DISABLE = "disable"  #: valid command with mode 0 (free-wheel)
    TIMEOUT = "timeout"  #: no valid command within the command timeout
    FAULT = "fault"  #: overtemperature or injected controller fault
    CLEAR = "clear"  #: error flags cleared (0 written to index 0x20) with no fault cause left


S, E = NodeState, NodeEvent

#: (state, event) -> next state. Everything not listed keeps the state.
TRANSITIONS: dict[tuple[NodeState, NodeEvent], NodeState] = {
    (S.BOOT, E.BOOTED): S.DISABLED,
    (S.BOOT, E.FAULT): S.FAULT,
    (S.DISABLED, E.ENABLE): S.ENABLED,
    (S.DISABLED, E.FAULT): S.FAULT,
    (S.ENABLED, E.DISABLE): S.DISABLED,
    (S.ENABLED, E.TIMEOUT): S.DISABLED,
    (S.ENABLED, E.FAULT): S.FAULT,
    (S.FAULT, E.CLEAR): S.DISABLED,
}

del S, E


def next_state(state: NodeState, event: NodeEvent) -> NodeState:
    """The state after ``event``; unchanged when the table has no entry for the pair."""
    return TRANSITIONS.get((state, event), state)


#: Flags that stay set until the host clears them (writes 0 to index 0x20).
LATCHED_FLAGS = ErrorFlag.BAD_FRAME | ErrorFlag.COUNTER_GAP
