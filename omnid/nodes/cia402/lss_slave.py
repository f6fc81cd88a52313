"""The CiA 305 LSS slave of one node: its state, the node-ID it will take, its answers.

:meth:`LssSlave.handle` takes the data of one frame on 0x7E5 and returns the answer's data (or
None) and an outcome that the bank counts (``lss_<outcome>``). A configured node-ID is
*pending*: the node takes it at its next NMT reset communication or reset node (CiA 305);
``store configuration`` hands it to :attr:`store` (the node's persistent state).
"""

from __future__ import annotations

from collections.abc import Callable

from omnid.protocol.canopen.lss import (
    BIT_TIMINGS,
    FAST_SCAN_CONFIRM,
    ConfigError,
    LssCommand,
    LssState,
    configure_answer,
    fast_scan_match,
    frame,
    u32_frame,
    u32_of,
)

C = LssCommand
#: the selective switch commands in their order, and identify remote slave's
_SELECTIVE = (
    C.SWITCH_SELECTIVE_VENDOR,
    C.SWITCH_SELECTIVE_PRODUCT,
    C.SWITCH_SELECTIVE_REVISION,
    C.SWITCH_SELECTIVE_SERIAL,
)
_IDENTIFY = tuple(range(C.IDENTIFY_VENDOR, C.IDENTIFY_SERIAL_HIGH + 1))
_INQUIRE = {C.INQUIRE_VENDOR: 0, C.INQUIRE_PRODUCT: 1, C.INQUIRE_REVISION: 2, C.INQUIRE_SERIAL: 3}
#: commands valid only in configuration state
_CONFIGURATION_ONLY = frozenset(
    {
        C.CONFIGURE_NODE_ID,
        C.CONFIGURE_BIT_TIMING,
        C.ACTIVATE_BIT_TIMING,
        C.STORE_CONFIGURATION,
        C.INQUIRE_NODE_ID,
        *_INQUIRE,
    }
)
#: bit rates the EDS lists (BaudRate_*): the table indices configure bit timing accepts
SUPPORTED_KBITPS = frozenset({125, 250, 500, 1000})

Outcome = str
#: stores ``node_id`` persistently; returns a :class:`ConfigError` code
Store = Callable[[int], int]


class LssSlave:
    """LSS address ``identity`` (0x1018 subs 1..4), the node-ID now and pending."""

    def __init__(self, identity: tuple[int, int, int, int], node_id: int, store: Store) -> None:
        self.identity = identity
        self.state = LssState.WAITING
        self.pending_id = node_id  #: taken at the next reset communication
        self.active_id = node_id
        self.store = store
        self.bit_timing = 0  #: the table index configured last (accepted, never applied)
        self._selective = 0  #: selective switch: how many address parts matched in order
        self._identify = 0  #: identify remote slave: how many range checks passed in order
        self._scan = 0  #: fast scan position (0 vendor .. 3 serial)

    def handle(self, data: bytes) -> tuple[bytes | None, Outcome]:
        """One master frame's data; ``(answer or None, outcome)``."""
        if len(data) != 8:
            return None, "rejected_length"
        try:
            cs = LssCommand(data[0])
        except ValueError:
            return None, "unknown_command"
        if cs in _CONFIGURATION_ONLY and self.state is not LssState.CONFIGURATION:
            return None, "wrong_state"
        if cs is C.SWITCH_STATE_GLOBAL:
            return self._switch_global(data[1])
        if cs in _SELECTIVE:
            return self._switch_selective(cs, data)
        if cs in _IDENTIFY:
            return self._identify_remote(cs, data)
        if cs is C.FAST_SCAN:
            return self._fast_scan(data)
        if cs is C.CONFIGURE_NODE_ID:
            return self._configure_node_id(data[1])
        if cs is C.CONFIGURE_BIT_TIMING:
            return self._configure_bit_timing(data[1], data[2])
        if cs is C.ACTIVATE_BIT_TIMING:
            return None, "activate_bit_timing_ignored"
        if cs is C.STORE_CONFIGURATION:
            error = self.store(self.pending_id)
            return configure_answer(cs, error), "stored" if error == 0 else "store_failed"
        if cs is C.INQUIRE_NODE_ID:
            return frame(cs, bytes([self.active_id])), "inquired"
        if cs in _INQUIRE:
            return u32_frame(cs, self.identity[_INQUIRE[cs]]), "inquired"
        return None, "ignored"  # a slave's own answers (0x44, 0x4F, 0x50) and 0x4C

    def _switch_global(self, mode: int) -> tuple[bytes | None, Outcome]:
        if mode not in (LssState.WAITING, LssState.CONFIGURATION):
            return None, "rejected_mode"
        self.state = LssState(mode)
        self._selective = 0
        return None, "switched"

    def _switch_selective(self, cs: LssCommand, data: bytes) -> tuple[bytes | None, Outcome]:
        if self.state is not LssState.WAITING:
            return None, "wrong_state"
        part = _SELECTIVE.index(cs)
        if part != self._selective or u32_of(data) != self.identity[part]:
            self._selective = 0
            return None, "selective_mismatch"
        self._selective += 1
        if self._selective < len(_SELECTIVE):
            return None, "selective_part"
        self._selective = 0
        self.state = LssState.CONFIGURATION
        return frame(C.SWITCH_SELECTIVE_RESPONSE), "switched"

    def _identify_remote(self, cs: LssCommand, data: bytes) -> tuple[bytes | None, Outcome]:
        step = cs - C.IDENTIFY_VENDOR
        value = u32_of(data)
        vendor, product, revision, serial = self.identity
        checks = (
            value == vendor,
            value == product,
            revision >= value,
            revision <= value,
            serial >= value,
            serial <= value,
        )
        if step != self._identify or not checks[step]:
            self._identify = 0
            return None, "identify_mismatch"
        self._identify += 1
        if self._identify < len(checks):
            return None, "identify_part"
        self._identify = 0
        return frame(C.IDENTIFY_SLAVE), "identified"

    def _fast_scan(self, data: bytes) -> tuple[bytes | None, Outcome]:
        if self.state is not LssState.WAITING:
            return None, "wrong_state"
        bit_check, sub, following = data[5], data[6], data[7]
        if bit_check == FAST_SCAN_CONFIRM:
            self._scan = 0
            return frame(C.IDENTIFY_SLAVE), "fast_scan"
        if sub > 3 or following > 3 or not fast_scan_match(self.identity, data, self._scan):
            return None, "fast_scan_mismatch"
        self._scan = following
        if bit_check == 0 and following < sub:
            self.state = LssState.CONFIGURATION
        return frame(C.IDENTIFY_SLAVE), "fast_scan"

    def _configure_node_id(self, node_id: int) -> tuple[bytes, Outcome]:
        cs = C.CONFIGURE_NODE_ID
        if not 1 <= node_id <= 127:  # 0xFF (un-configure) is not supported: the node keeps one
            return configure_answer(cs, ConfigError.OUT_OF_RANGE), "node_id_out_of_range"
        self.pending_id = node_id
        return configure_answer(cs, ConfigError.SUCCESS), "node_id_configured"

    def _configure_bit_timing(self, table: int, index: int) -> tuple[bytes, Outcome]:
        cs = C.CONFIGURE_BIT_TIMING
        if table != 0 or BIT_TIMINGS.get(index) not in SUPPORTED_KBITPS:
            return configure_answer(cs, ConfigError.OUT_OF_RANGE), "bit_timing_unsupported"
        self.bit_timing = index
        return configure_answer(cs, ConfigError.SUCCESS), "bit_timing_configured"
