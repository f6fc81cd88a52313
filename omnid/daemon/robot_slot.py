"""One robot of the running daemon: its batch row, its built drive and auxiliary node groups."""

from __future__ import annotations

from typing import TYPE_CHECKING

from omnid.daemon.events import EventSink
from omnid.nodes import DriveView

if TYPE_CHECKING:
    from omnid.daemon.composition import RobotSetup
    from omnid.daemon.stats import Counters
    from omnid.nodes.drive_bank import DriveBank, NodeGroup
    from omnid.physics import Robots
    from omnid.profiles.base import DriveUnit
    from omnid.protocol import CanFrame


class RobotSlot:
    """Robot ``index`` of the batch: its drive (``bank``) and auxiliary ``groups`` on
    ``DriveView(robots, index)``, and a sink of its own node events."""

    def __init__(self, setup: RobotSetup, robots: Robots, index: int, counters: Counters) -> None:
        self.setup = setup
        self.index = index
        self.name = setup.name
        self.channel = setup.channel
        #: this robot's node events only (the daemon's sink gets them too)
        self.events = EventSink(counters, count=None)
        view = DriveView(robots, index)
        controller = setup.robot.controller
        self.drive: DriveUnit = setup.drive.build(view, setup.firmware, controller)
        self.bank: DriveBank = self.drive.bank
        self.auxiliary: tuple[NodeGroup, ...] = tuple(
            aux.build(view, controller) for aux in setup.auxiliary
        )
        #: every group of nodes, the drive first: frames of a tick leave in this order
        self.groups: tuple[NodeGroup, ...] = (self.bank, *self.auxiliary)
        self.owners: dict[int, NodeGroup] = {
            i: group
            for group, ids in zip(
                self.groups,
                (setup.drive.own_ids(), *(a.own_ids() for a in setup.auxiliary)),
                strict=True,
            )
            for i in ids
        }

    def boot(self, t_s: float) -> list[CanFrame]:
        """Every group's boot frames."""
        return [f for group in self.groups for f in group.boot(t_s)]

    def on_tick(self, t_s: float) -> list[CanFrame]:
        """Every group's frames due at ``t_s``, the drive's first."""
        if not self.auxiliary:
            return self.bank.on_tick(t_s)
        return [f for group in self.groups for f in group.on_tick(t_s)]

    def counters(self) -> dict[str, dict[str, int]]:
        """The drive's counters under ``node``, each auxiliary group's under its name."""
        out = {"node": self.bank.counters}
        for aux, group in zip(self.setup.auxiliary, self.auxiliary, strict=True):
            out[aux.name] = group.counters
        return out
