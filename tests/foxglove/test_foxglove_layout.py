"""The shipped Foxglove layout: in sync with its builder, packaged, and every series and topic
it names exists on the bridge's channels."""

from __future__ import annotations

import json
import re
from typing import Any

from omnid.foxglove.layout import layout_json, shipped_layout_text
from omnid.foxglove.signals import signals_schema, topics


def _panels(node: Any) -> list[dict[str, Any]]:
    if node.get("type") == "panel":
        return [node]
    return [p for item in node.get("items", []) for p in _panels(item["content"])]


def test_shipped_layout_is_the_built_one() -> None:
    assert shipped_layout_text() == layout_json("robot1")


def test_layout_panels_name_existing_topics_and_signal_fields() -> None:
    layout = json.loads(shipped_layout_text())
    panels = _panels(layout["content"])
    assert {p["panelType"] for p in panels} == {"ThreeDee", "Plot", "Log"}
    t = topics("robot1")
    log = next(p for p in panels if p["panelType"] == "Log")
    assert log["config"]["topicToRender"] == t["log"]
    schema = signals_schema()["properties"]
    wheel = schema["wheels"]["items"]["properties"]
    values = [s["value"] for p in panels if p["panelType"] == "Plot" for s in p["config"]["paths"]]
    assert len(values) == 12  # slip x3, current x3, command and twist x3
    for value in values:
        topic, _, path = value.partition(".")
        assert topic == t["signals"]
        if m := re.fullmatch(r"wheels\[([0-2])\]\.(\w+)", path):
            assert m.group(2) in wheel
        else:
            group, name = path.split(".")
            assert name in schema[group]["properties"], value
