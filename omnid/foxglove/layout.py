"""The shipped Foxglove layout (``omnid/foxglove/layout.json``), built with the SDK's layout types.

3D panel with the field and the robot, plots of slip and motor current per wheel, the
velocity command against the twist, and the log. Regenerate the file after a change with
``python -m omnid.foxglove.layout > omnid/foxglove/layout.json`` (a test checks it is in sync).
"""

from __future__ import annotations

import json
from importlib import resources

import foxglove.layouts as fl

from omnid.foxglove.signals import FIELD_FRAME, topics


def _wheels(signals: str, field: str, unit: str) -> fl.PlotPanel:
    series = [
        fl.PlotSeries(value=f"{signals}.wheels[{i}].{field}", label=f"wheel {i + 1} [{unit}]")
        for i in range(3)
    ]
    return fl.PlotPanel(config=fl.PlotConfig(paths=series), title=f"{field} per wheel")


def _command_vs_twist(signals: str) -> fl.PlotPanel:
    series = []
    for name in ("vx_mps", "vy_mps", "omega_radps"):
        series.append(fl.PlotSeries(value=f"{signals}.command.{name}", label=f"command {name}"))
        series.append(fl.PlotSeries(value=f"{signals}.twist.{name}", label=f"twist {name}"))
    return fl.PlotPanel(config=fl.PlotConfig(paths=series), title="command against twist")


def build_layout(robot: str = "robot1") -> fl.Layout:
    """The layout for ``robot``'s topics."""
    t = topics(robot)
    scene = fl.ThreeDeePanel(
        config=fl.ThreeDeeConfig(follow_tf=FIELD_FRAME, follow_mode="follow-none"),
        title=f"{robot} in the field",
    )
    plots = fl.SplitContainer(
        direction="column",
        items=[
            fl.SplitItem(content=_wheels(t["signals"], "slip_mps", "m/s")),
            fl.SplitItem(content=_wheels(t["signals"], "current_a", "A")),
            fl.SplitItem(content=_command_vs_twist(t["signals"])),
        ],
    )
    left = fl.SplitContainer(
        direction="column",
        items=[
            fl.SplitItem(proportion=3, content=scene),
            fl.SplitItem(
                proportion=1, content=fl.LogPanel(config=fl.LogConfig(topic_to_render=t["log"]))
            ),
        ],
    )
    return fl.Layout(
        content=fl.SplitContainer(
            direction="row",
            items=[
                fl.SplitItem(proportion=3, content=left),
                fl.SplitItem(proportion=2, content=plots),
            ],
        )
    )


def layout_json(robot: str = "robot1") -> str:
    """The layout as indented JSON text (what ``layout.json`` holds)."""
    return json.dumps(json.loads(build_layout(robot).to_json()), indent=2) + "\n"


def shipped_layout_text() -> str:
    """The text of the packaged ``layout.json``."""
    return resources.files("omnid.foxglove").joinpath("layout.json").read_text(encoding="utf-8")


if __name__ == "__main__":
    print(layout_json(), end="")
