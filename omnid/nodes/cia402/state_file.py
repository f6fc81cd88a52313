"""A node's persistent state (``cia402.state_dir``): values saved by 0x1010, the LSS node-ID.

One JSON file per node, ``<state_dir>/<bus channel>-node<configured node-ID>.json`` (a node is
named by its bus and its node-ID as configured, as on the wire), written atomically: a
temporary file in the same directory, flushed to disk, renamed over the old one.

    {"format": 1, "node_id": 5, "saved": {"1017sub0": 250, "2005sub0": {"hex": "0102"}}}
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from omnid.errors import OperationError
from omnid.protocol.canopen.datatypes import Value

FORMAT = 1


class StateFileError(OperationError):
    """The state file cannot be read or written; names the file."""


def state_path(state_dir: str, channel: str, node_id: int) -> Path | None:
    """The file of node ``node_id`` on ``channel``; None when no state directory is set."""
    if not state_dir:
        return None
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in channel) or "bus"
    return Path(state_dir) / f"{safe}-node{node_id}.json"


def _key(k: int) -> str:
    return f"{k >> 8:04X}sub{k & 0xFF:X}"


def _unkey(text: str) -> int:
    index, _, sub = text.partition("sub")
    return int(index, 16) << 8 | int(sub, 16)


def _encode(value: Value) -> Any:
    return {"hex": value.hex()} if isinstance(value, bytes) else value


def _decode(value: Any) -> Value:
    if isinstance(value, dict):
        return bytes.fromhex(str(value["hex"]))
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"not a value: {value!r}")
    return value


class StateFile:
    """Read and write one node's state file (``path`` None: nothing persists)."""

    def __init__(self, path: Path | None) -> None:
        self.path = path
        self.writes = 0

    def load(self) -> tuple[dict[int, Value], int | None]:
        """``(saved values by key, stored node-ID or None)``; empty when there is no file."""
        if self.path is None or not self.path.exists():
            return {}, None
        try:
            data = json.loads(self.path.read_text(encoding="utf-8"))
            saved = {_unkey(k): _decode(v) for k, v in data.get("saved", {}).items()}
            node_id = data.get("node_id")
            if node_id is not None and not (isinstance(node_id, int) and 1 <= node_id <= 127):
                raise ValueError(f"node_id {node_id!r} is not 1..127")
        except (OSError, ValueError, KeyError, AttributeError, TypeError) as exc:
            raise StateFileError(f"{self.path}: cannot read the node's state: {exc}") from exc
        return saved, node_id

    def write(self, saved: dict[int, Value], node_id: int | None) -> None:
        """Replace the file with ``saved`` and ``node_id`` (atomic; OSError on failure)."""
        if self.path is None:
            return
        data = {
            "format": FORMAT,
            "node_id": node_id,
            "saved": {_key(k): _encode(v) for k, v in sorted(saved.items())},
        }
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=self.path.name, suffix=".tmp", dir=self.path.parent)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump(data, f, indent=1)
                f.write("\n")
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        self.writes += 1
