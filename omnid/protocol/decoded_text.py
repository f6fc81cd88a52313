"""Frames as ``cantools decode --single-line`` prints them: ``MC1_Feedback(EncoderCount: 293438
counts, ActualSpeed: 690 rpm, Current: 0.908 A)``, message and signal names from the DBC."""

from __future__ import annotations

from typing import Any

from omnid.protocol.codec import parse_dbc
from omnid.protocol.frames import CanFrame


class DecodedText:
    """One DBC's frames as text, IDs moved by ``id_offset`` as on a bus with that offset.

    Decodes like ``cantools decode --no-strict`` (a short frame, e.g. a Sync of DLC 0, decodes
    what it has); an unknown ID gives cantools' ``Unknown frame id ...``.

    >>> from omnid.protocol.files import default_dbc_text
    >>> text = DecodedText(default_dbc_text())
    >>> text.frame(CanFrame(0x181, bytes.fromhex("3E7A0400B2028C03")))
    'MC1_Feedback(EncoderCount: 293438 counts, ActualSpeed: 690 rpm, Current: 0.908 A)'
    """

    def __init__(self, dbc_text: str, id_offset: int = 0, name: str = "DBC") -> None:
        self._db = parse_dbc(dbc_text, name)
        self.id_offset = id_offset

    def frame(self, frame: CanFrame) -> str:
        """``Message(Signal: value unit, ...)`` of ``frame``."""
        frame_id = frame.can_id - self.id_offset
        try:
            message = self._db.get_message_by_frame_id(frame_id)
        except KeyError:
            return f"Unknown frame id {frame.can_id} (0x{frame.can_id:x})"
        if message.is_extended_frame != frame.is_extended:
            return f"Unknown frame id {frame.can_id} (0x{frame.can_id:x})"
        try:
            values = message.decode_simple(
                frame.data, decode_choices=True, allow_truncated=True, allow_excess=True
            )
        except Exception as exc:  # cantools' DecodeError and friends: its text, as cantools
            return str(exc)
        return f"{message.name}({', '.join(_signals(message, values))})"


def _signals(message: Any, values: dict[str, Any]) -> list[str]:
    """``Name: value unit`` per decoded signal, in the DBC's order (cantools' format_signals)."""
    out = []
    for signal in message.signals:
        if signal.name not in values:
            continue
        value = values[signal.name]
        if signal.unit is None or not isinstance(value, (int, float)):
            out.append(f"{signal.name}: {value}")
        else:
            out.append(f"{signal.name}: {value} {signal.unit}")
    return out
