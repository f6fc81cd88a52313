"""Helpers of the plugin's tests: the emulator threads alive, a raw command frame."""

from __future__ import annotations

import threading

import can


def omnid_threads() -> list[str]:
    """Threads an emulator starts (the daemon's loop and its bus reader)."""
    return [
        t.name
        for t in threading.enumerate()
        if t.name.startswith("omnid-testing-") or t.name == "omnid-can-rx"
    ]


def command(node: int, rpm: float, counter: int, mode: int = 1) -> can.Message:
    """``MC{node}_Command``: target speed 0.1 rpm int32, mode, rolling counter."""
    data = round(rpm * 10).to_bytes(4, "little", signed=True) + bytes([mode, counter, 0, 0])
    return can.Message(arbitration_id=0x200 + node, data=data, is_extended_id=False)
