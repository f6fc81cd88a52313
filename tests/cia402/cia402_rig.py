"""A CiA 402 test rig: the real physics and a Cia402Bank, driven frame by frame and tick by tick.

Frames are ``(can_id, data)`` pairs so tables read like a candump. ``tick`` advances the physics
one controller period and collects what the nodes send, as the daemon does.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from omnid.nodes import DriveView, FirmwareParams
from omnid.nodes.cia402 import Cia402Bank, Cia402Params
from omnid.physics import RobotParams, Robots
from omnid.protocol import CanFrame
from omnid.protocol.files import cia402_eds_text

Frame = tuple[int, bytes]


def h(text: str) -> bytes:
    """Bytes from spaced hex (``"40 00 10 00"``)."""
    return bytes.fromhex(text)


@dataclass
class Rig:
    """Robot 0 of a one-robot batch with its three CANopen drives."""

    params: Cia402Params = field(default_factory=Cia402Params)
    robot: RobotParams = field(default_factory=RobotParams)
    log: list[Frame] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.robots = Robots(self.robot)
        self.view = DriveView(self.robots, 0)
        self.bank = Cia402Bank(
            self.params, self.view, FirmwareParams(), self.robot.controller, cia402_eds_text()
        )

    @property
    def t_s(self) -> float:
        return float(self.robots.t_s)

    def _keep(self, frames: list[CanFrame]) -> list[Frame]:
        out = [(f.can_id, bytes(f.data)) for f in frames]
        self.log += out
        return out

    def boot(self) -> list[Frame]:
        return self._keep(self.bank.boot(self.t_s))

    def send(self, can_id: int, data: bytes | str, **flags: bool) -> list[Frame]:
        """One received frame; the frames sent in answer."""
        raw = h(data) if isinstance(data, str) else data
        return self._keep(self.bank.handle(CanFrame(can_id, raw, **flags), self.t_s))

    def tick(self, n: int = 1) -> list[Frame]:
        """``n`` controller periods; every frame the nodes sent meanwhile."""
        out: list[Frame] = []
        for _ in range(n):
            self.robots.tick()
            out += self._keep(self.bank.on_tick(self.t_s))
        return out

    def run(self, seconds: float) -> list[Frame]:
        return self.tick(round(seconds / self.robot.controller.period_s))

    def sdo(self, node_id: int, request: str) -> bytes:
        """An SDO request's one answer (data of 0x580 + node)."""
        answers = [d for i, d in self.send(0x600 + node_id, request) if i == 0x580 + node_id]
        assert len(answers) == 1, answers
        return answers[0]

    def sync(self, counter: int | None = None) -> list[Frame]:
        return self.send(0x080, b"" if counter is None else bytes([counter]))

    def start(self) -> None:
        """NMT start all."""
        assert self.send(0x000, "01 00") == []
