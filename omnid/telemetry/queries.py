"""Answers to queries on ``omnid/<robot>/**`` (run on the event loop thread).

Keys: ``state`` (latest record, in the configured encoding), ``info``, ``params`` (what
control changed), ``events`` (recent history), ``counters``. A query on the concrete key
``control/<name>`` with a JSON payload is a control request; wildcards never trigger one.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any, Protocol

import zenoh

from omnid.telemetry.requests import ControlError
from omnid.telemetry.state_record import (
    BINARY_ENCODING,
    JSON_ENCODING,
    StateSnapshot,
    encode_binary,
    encode_json,
)

_JSON = zenoh.Encoding("application/json")


class Answerer(Protocol):
    """What the answers read: the telemetry service's public face (loop thread only)."""

    @property
    def prefix(self) -> str:
        """``omnid/<robot>``."""

    @property
    def binary(self) -> bool:
        """Whether state records use the binary encoding (else JSON)."""

    def current_state(self) -> StateSnapshot:
        """The latest state snapshot."""

    def info(self) -> dict[str, Any]:
        """The ``info`` answer."""

    def control_state(self) -> dict[str, Any]:
        """The ``params`` answer."""

    def recent_events(self) -> list[dict[str, Any]]:
        """The ``events`` answer."""

    def all_counters(self) -> dict[str, dict[str, Any]]:
        """The ``counters`` answer."""

    def world_state(self) -> dict[str, Any] | None:
        """The ``world`` answer (None: no world, no reply)."""

    def sensor_frame(self, kind: str) -> dict[str, Any] | None:
        """The latest ``vision`` or ``localization`` frame (None: no reply)."""

    def control(self, name: str, payload: Any, source: str = "zenoh") -> dict[str, Any]:
        """Apply a control request; raises :class:`ControlError` when refused."""


def _is_concrete(key: str) -> bool:
    return "*" not in key and "$" not in key


def answer_query(service: Answerer, query: zenoh.Query) -> None:
    """Reply to ``query``: control request or latest values of every intersecting key."""
    key = str(query.key_expr)
    control_prefix = f"{service.prefix}/control/"
    if key.startswith(control_prefix) and _is_concrete(key):
        _answer_control(service, query, key, key[len(control_prefix) :])
        return
    selector = zenoh.KeyExpr(key)
    for name, produce in _readers(service).items():
        full = f"{service.prefix}/{name}"
        if selector.intersects(full):
            payload, encoding = produce()
            if payload is not None:
                query.reply(full, payload, encoding=encoding)


def _readers(service: Answerer) -> dict[str, Callable[[], tuple[bytes | None, Any]]]:
    def state() -> tuple[bytes | None, Any]:
        snap = service.current_state()
        if service.binary:
            return encode_binary(snap), zenoh.Encoding(BINARY_ENCODING)
        return encode_json(snap), zenoh.Encoding(JSON_ENCODING)

    def as_json(produce: Callable[[], Any]) -> Callable[[], tuple[bytes | None, Any]]:
        return lambda: (json.dumps(produce()).encode(), _JSON)

    def sensor(kind: str) -> Callable[[], tuple[bytes | None, Any]]:
        def produce() -> tuple[bytes | None, Any]:
            frame = service.sensor_frame(kind)
            return (None, None) if frame is None else (json.dumps(frame).encode(), _JSON)

        return produce

    def world() -> tuple[bytes | None, Any]:
        record = service.world_state()
        return (None, None) if record is None else (json.dumps(record).encode(), _JSON)

    return {
        "state": state,
        "info": as_json(service.info),
        "params": as_json(service.control_state),
        "events": as_json(service.recent_events),
        "counters": as_json(service.all_counters),
        "world": world,
        "vision": sensor("vision"),
        "localization": sensor("localization"),
    }


def _answer_control(service: Answerer, query: zenoh.Query, key: str, name: str) -> None:
    def refuse(message: str) -> None:
        query.reply_err(json.dumps({"error": message}).encode(), encoding=_JSON)

    if "/" in name:
        refuse(f"unknown control key {key}")
        return
    raw = query.payload
    if raw is None:
        refuse(f"control.{name}: send a JSON object as the query payload (may be {{}})")
        return
    try:
        payload = json.loads(raw.to_bytes() or b"{}")
    except (ValueError, UnicodeDecodeError) as exc:
        refuse(f"control.{name}: payload is not JSON: {exc}")
        return
    try:
        record = service.control(name, payload)
    except ControlError as exc:
        refuse(str(exc))
        return
    query.reply(key, json.dumps({"ok": True, **record}).encode(), encoding=_JSON)
