"""What a node sends: ``(cob_id, data)`` pairs (the bank wraps them in CAN frames)."""

from __future__ import annotations

#: frames of one node, in the order they leave
Out = list[tuple[int, bytes]]
