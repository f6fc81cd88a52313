"""A team daemon on a thread (lockstep, virtual buses) and a host bus per channel."""

from __future__ import annotations

import asyncio
import concurrent.futures
import threading
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, TypeVar

import can

from omnid.config import Config, load_config
from omnid.daemon.clock import new_event_loop
from omnid.daemon.core import Daemon
from omnid.daemon.runner import setup_from_config
from omnid.protocol import CanFrame, Command, Protocol, Sync
from omnid.protocol.files import default_dbc_text

T = TypeVar("T")


def team_config(
    tmp_path: Path, toml: str, sets: Iterable[str] = (), lockstep: bool = True
) -> Config:
    """The config of ``toml`` (a ``[team]`` table) on virtual buses, in lockstep by default."""
    path = tmp_path / "team.toml"
    path.write_text(toml, encoding="utf-8")
    base = ['bus.interface="virtual"', f"daemon.lockstep={'true' if lockstep else 'false'}"]
    return load_config(preset=None, files=[path], env={}, sets=[*base, *sets])


def cia402_pair_config(tmp_path: Path, bus: str) -> Config:
    """Two CiA 402 robots on channel ``bus``: a on nodes 1-3, b on nodes 4-6."""
    toml = (
        f'[team.robots.a]\nchannel = "{bus}"\n'
        f'[team.robots.b]\nchannel = "{bus}"\ncia402.node_ids = [4, 5, 6]\n'
    )
    return team_config(tmp_path, toml, ['protocol.profile="cia402"'])


def protocol(id_offset: int = 0) -> Protocol:
    """omnid.dbc with every ID moved by ``id_offset`` (a robot's host-side codec)."""
    return Protocol.from_dbc_text(default_dbc_text(), None, id_offset)


def to_message(frame: CanFrame) -> can.Message:
    return can.Message(
        arbitration_id=frame.can_id, data=frame.data, is_extended_id=frame.is_extended
    )


class TeamRun:
    """Context manager: the daemon of ``config`` runs; host buses on each robot channel."""

    def __init__(self, config: Config, services: Iterable[Any] = ()) -> None:
        self.setup = setup_from_config(config, services=list(services))
        self.channels = sorted({m.channel for m in self.setup.robots})
        self.hosts = {ch: can.Bus(interface="virtual", channel=ch) for ch in self.channels}
        self.daemon: Daemon | None = None
        self.error: BaseException | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._booted = threading.Event()
        self._thread = threading.Thread(target=self._main, name="test-team-daemon")

    def _main(self) -> None:
        loop = self._loop = new_event_loop(True)
        try:
            self._stop = asyncio.Event()
            self.daemon = Daemon(self.setup)
            self.daemon.events.subscribe(
                lambda e: self._booted.set() if getattr(e, "kind", "") == "started" else None
            )
            loop.run_until_complete(self.daemon.run(self._stop))
        except BaseException as exc:
            self.error = exc
        finally:
            self._booted.set()
            loop.run_until_complete(loop.shutdown_default_executor())
            loop.close()

    def __enter__(self) -> TeamRun:
        self._thread.start()
        self._booted.wait(60)
        if self.error is not None:
            self.__exit__()
            raise self.error
        return self

    def __exit__(self, *exc: object) -> None:
        if self._thread.is_alive() and self._loop is not None and self._stop is not None:
            self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(10)
        for bus in self.hosts.values():
            bus.shutdown()

    def call(self, fn: Callable[[], T]) -> T:
        """Run ``fn()`` on the daemon's loop (between two frames) and return its result."""
        assert self._loop is not None
        fut: concurrent.futures.Future[T] = concurrent.futures.Future()

        def run() -> None:
            try:
                fut.set_result(fn())
            except BaseException as exc:
                fut.set_exception(exc)

        self._loop.call_soon_threadsafe(run)
        return fut.result(10)

    def send(self, channel: str, frame: CanFrame) -> None:
        self.hosts[channel].send(to_message(frame))

    def step(
        self,
        channel: str,
        syncs: int,
        commands: dict[str, list[CanFrame]] | None = None,
        sync_offset: int = 0,
    ) -> None:
        """``syncs`` cycles: each sends ``commands`` (channel -> frames), then a Sync (of the
        robot at ``sync_offset``) on ``channel``; waits until the daemon has handled them."""
        assert self.daemon is not None
        sync = to_message(protocol(sync_offset).encode(Sync(None)))
        start = self.call(lambda: self.daemon.counters.get("syncs"))  # type: ignore[union-attr]
        for _ in range(syncs):
            sent = self._rx_frames()
            for ch, frames in (commands or {}).items():
                for frame in frames:
                    self.send(ch, frame)
                    sent += 1
            # frames of other channels come in on other reader threads: let them land first
            self._wait_rx(sent)
            self.hosts[channel].send(sync)
        for _ in range(2000):
            done = self.call(lambda: self.daemon.counters.get("syncs"))  # type: ignore[union-attr]
            if done >= start + syncs:
                return
            threading.Event().wait(0.005)
        raise TimeoutError(f"daemon handled {done - start} of {syncs} syncs")

    def _rx_frames(self) -> int:
        return int(self.call(lambda: self.daemon.counters.get("rx_frames")))  # type: ignore[union-attr]

    def _wait_rx(self, frames: int) -> None:
        for _ in range(2000):
            if self._rx_frames() >= frames:
                return
            threading.Event().wait(0.001)
        raise TimeoutError(f"daemon received {self._rx_frames()} of {frames} frames")

    def truth(self, index: int) -> dict[str, Any]:
        """Robot ``index``'s ground truth: pose, chassis speed and motor speeds."""

        def read() -> dict[str, Any]:
            assert self.daemon is not None
            r = self.daemon.robots
            return {
                "x_m": float(r.x_m[index]),
                "y_m": float(r.y_m[index]),
                "heading_rad": float(r.heading_rad[index]),
                "omega_radps": float(r.omega_radps[index]),
                "motor_radps": [float(v) for v in r.motor_radps[index]],
                "mass_kg": float(r.params(index).robot.mass_kg),
            }

        return self.call(read)

    def received(self, channel: str) -> list[can.Message]:
        """Every frame the host on ``channel`` has received so far."""
        out = []
        while (msg := self.hosts[channel].recv(0.0)) is not None:
            out.append(msg)
        return out


def drive(offset: int = 0, rpm: float = 1000.0, counter: int = 0) -> list[CanFrame]:
    """Speed commands to the three nodes of a robot at ``offset`` (a spin: all wheels alike)."""
    proto = protocol(offset)
    return [proto.encode(Command(n, rpm, 1, counter)) for n in (1, 2, 3)]
