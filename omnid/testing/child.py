"""The child-process emulator: ``omnid run`` as a separate process, the way the software meets it.

The daemon runs in lockstep (or real time) on a bus both processes reach: ``socketcan``
(vcan0 in the VM tier), or, where the kernel has no CAN, its in-process ``virtual`` bus served
over TCP by ``omnid run --socketcand`` (python-can's ``socketcand`` client on the test side).
Ground truth, control requests, counters and events go over zenoh, to a port picked free for
this emulator (never the default 7448), exactly as ``omnid query`` / ``omnid control`` do.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from typing import IO, Any

from omnid.testing.emulator import Emulator
from omnid.testing.options import EmulatorError, EmulatorOptions
from omnid.testing.truth import GroundTruth

#: interfaces a child process can share with the test process
CHILD_INTERFACES = ("socketcan", "socketcand")
_START_ATTEMPTS = 3
_STOP_TIMEOUT_S = 5.0


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago (the caller retries if taken)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def _socketcand_available() -> bool:
    try:
        import omnid.socketcand.provider  # noqa: F401
    except ModuleNotFoundError:
        return False
    return True


class ChildProcessEmulator(Emulator):
    """``omnid run`` in a child process; see the module doc."""

    def __init__(self, options: EmulatorOptions) -> None:
        interface = "socketcand" if options.interface == "virtual" else options.interface
        if interface not in CHILD_INTERFACES:
            raise EmulatorError(
                f"process=True cannot use interface {options.interface!r}: the child process "
                "and the test need a bus they both reach: socketcan (vcan0; in the VM tier, "
                "scripts/vm-test) or socketcand (omnid run --socketcand)"
            )
        if interface == "socketcand" and not _socketcand_available():
            raise EmulatorError(
                "process=True without kernel CAN needs omnid's socketcand server "
                "(omnid run --socketcand), which this omnid does not have; use "
                "interface='socketcan' with a vcan channel, or process=False"
            )
        options.check()
        # the daemon's own bus: the vcan channel, or a fresh virtual channel served by socketcand
        # (a team: the first robot's channel carries the Syncs)
        super().__init__(options, options.load())
        self.interface = interface
        self.settle_s = 0.005 if interface == "socketcand" else 0.002
        self._t_s = 0.0
        self._proc: subprocess.Popen[bytes] | None = None
        self._log: IO[bytes] | None = None
        self._session: Any = None
        self.zenoh_port = 0
        self.socketcand_port = 0
        try:
            self._start()
            self._open_host()
        except BaseException:
            with contextlib.suppress(EmulatorError):  # the start error says it better
                self.close()
            raise

    # -- start --------------------------------------------------------------------------------

    def argv(self) -> list[str]:
        """The ``omnid run`` command line of the child."""
        opts = self.options
        rate_hz = float(self.config.value("controller.rate_hz"))
        daemon_bus = "virtual" if self.interface == "socketcand" else self.interface
        argv = [sys.executable, "-m", "omnid", "run", "--preset", opts.preset]
        if opts.config is not None:
            argv += ["--config", str(opts.config)]
        for item in opts.config_sets(self.channel):
            argv += ["--set", item]
        argv += [
            "--set",
            f"bus.interface={json.dumps(daemon_bus)}",
            # every tick's state is the one a query reads (ground truth at the exact time)
            "--set",
            f"telemetry.state_rate_hz={rate_hz:g}",
            "--zenoh-listen",
            f"tcp/127.0.0.1:{self.zenoh_port}",
        ]
        for key, value in opts.bus_args.items():
            argv += ["--bus-arg", f"{key}={value}"]
        for item in opts.team:  # NAME=CHANNEL[@ID_OFFSET] (checked by EmulatorOptions.check)
            argv += ["--robot", item]
        if self.interface == "socketcand":
            argv += ["--socketcand", f"127.0.0.1:{self.socketcand_port}"]
        return argv

    @property
    def bus_kwargs(self) -> dict[str, Any]:
        """``can.Bus`` arguments of the software: socketcan, or socketcand on the child's port."""
        if self.interface == "socketcand":
            return {
                "interface": "socketcand",
                "host": "127.0.0.1",
                "port": self.socketcand_port,
                "channel": self.channel,
            }
        return {"interface": self.interface, "channel": self.channel, **self.options.bus_args}

    def _start(self) -> None:
        env = {k: v for k, v in os.environ.items() if not k.startswith("OMNID_")}
        for attempt in range(1, _START_ATTEMPTS + 1):
            self.zenoh_port = free_port()
            self.socketcand_port = free_port() if self.interface == "socketcand" else 0
            self._log = tempfile.TemporaryFile()  # noqa: SIM115 (lives as long as the child)
            self._proc = subprocess.Popen(
                self.argv(), stdout=self._log, stderr=subprocess.STDOUT, env=env
            )
            if self._wait_alive():
                self._t_s = float(self._get("info")["t_s"])
                return
            output = self.output()
            taken = "already in use" in output.lower() or "hold the port" in output
            if taken and attempt < _START_ATTEMPTS:  # a port was taken meanwhile: new ports
                self._stop_child()
                self._log.close()
                continue
            raise EmulatorError(f"omnid run did not start:\n{output[-3000:]}")

    def _wait_alive(self) -> bool:
        from omnid.telemetry.client import wait_alive
        from omnid.telemetry.session import SessionSpec, open_session

        assert self._proc is not None
        deadline = time.monotonic() + self.options.start_timeout_s
        while time.monotonic() < deadline:
            if self._proc.poll() is not None:
                return False
            if self._session is None:
                spec = SessionSpec(connect=(f"tcp/127.0.0.1:{self.zenoh_port}",))
                self._session = open_session(spec)
            if wait_alive(self._session, self.robot, 0.5):
                return True
            time.sleep(0.05)
        raise EmulatorError(
            f"omnid run did not come up within {self.options.start_timeout_s:g} s:\n"
            f"{self.output()[-3000:]}"
        )

    def output(self) -> str:
        """What the child printed so far (stdout and stderr)."""
        if self._log is None:
            return ""
        self._log.flush()
        self._log.seek(0)
        return self._log.read().decode("utf-8", "replace")

    # -- zenoh ---------------------------------------------------------------------------------

    def _replies(
        self, key: str, payload: bytes | None = None, robot: str | None = None
    ) -> list[Any]:
        self._check_open()
        if self._session is None:
            raise EmulatorError("no zenoh session to the child")
        kwargs: dict[str, Any] = {"timeout": self.options.wait_timeout_s}
        if payload is not None:
            kwargs["payload"] = payload
        return list(self._session.get(f"omnid/{robot or self.robot}/{key}", **kwargs))

    def _get(self, key: str, robot: str | None = None) -> Any:
        from omnid.telemetry.client import decode_value

        for reply in self._replies(key, robot=robot):
            if reply.ok is not None:
                return decode_value(reply.ok)
        self._check_child()
        raise EmulatorError(f"no answer to omnid/{robot or self.robot}/{key} from the child")

    def _check_child(self) -> None:
        if self._proc is not None and self._proc.poll() is not None:
            raise EmulatorError(
                f"omnid run exited with {self._proc.returncode}:\n{self.output()[-3000:]}"
            )

    # -- Emulator -----------------------------------------------------------------------------

    @property
    def time_s(self) -> float:
        """Simulation time last read from the child (after each advance, exact)."""
        return self._t_s

    def _wait_time(
        self, target_s: float, timeout_s: float | None = None, strict: bool = True
    ) -> bool:
        wait_s = self.options.wait_timeout_s if timeout_s is None else timeout_s
        deadline = time.monotonic() + wait_s
        pause_s = 0.0002
        while True:
            t_s = float(self._get("info")["t_s"])
            self._t_s = t_s
            if t_s + 1e-9 >= target_s:
                return True
            if time.monotonic() > deadline:
                if not strict:
                    return False
                raise EmulatorError(
                    f"omnid run did not reach t = {target_s:.4f} s within {wait_s:g} s "
                    f"(at {t_s:.4f} s)"
                )
            time.sleep(pause_s)
            pause_s = min(pause_s * 2, 0.01)

    def advance(self, seconds: float) -> float:
        """As :meth:`Emulator.advance`; in real time the clock is read back from the child."""
        t_s = super().advance(seconds)
        if not self.lockstep:
            self._t_s = t_s = float(self._get("info")["t_s"])
        return t_s

    def ground_truth(self, robot: str | None = None) -> GroundTruth:
        """The state record over zenoh (published every tick, so it is of the time now)."""
        record = self._get("state", robot)
        if self.has_world:
            record["ball"] = self.world(robot)["ball"]
        truth = GroundTruth.from_record(record)
        self._t_s = max(self._t_s, truth.t_s) if self.lockstep else truth.t_s
        return truth

    def sensor(self, kind: str, robot: str | None = None) -> dict[str, Any] | None:
        """The child's latest frame of ``kind`` (its ``omnid/<robot>/<kind>`` query)."""
        from omnid.telemetry.client import decode_value

        if kind not in ("vision", "localization"):
            raise EmulatorError(f"sensor {kind!r}: one of vision, localization")
        for reply in self._replies(kind, robot=robot):
            if reply.ok is not None:
                frame: dict[str, Any] = decode_value(reply.ok)
                return frame
        return None

    def world(self, robot: str | None = None) -> dict[str, Any]:
        """The ``world`` query of the child."""
        if not self.has_world:
            raise EmulatorError("no world: this emulator runs with field.preset = 'none'")
        out: dict[str, Any] = self._get("world", robot)
        return out

    def control(self, name: str, robot: str | None = None, **payload: Any) -> dict[str, Any]:
        """A control query, as ``omnid control --robot`` sends it."""
        from omnid.telemetry.client import decode_value
        from omnid.telemetry.requests import ControlError

        for reply in self._replies(f"control/{name}", json.dumps(payload).encode(), robot):
            if reply.ok is not None:
                answer: dict[str, Any] = decode_value(reply.ok)
                answer.pop("ok", None)
                return answer
            error = decode_value(reply.err)
            raise ControlError(error.get("error", str(error)) if isinstance(error, dict) else error)
        self._check_child()
        raise EmulatorError(f"no answer to control/{name} from the child")

    def counters(self) -> dict[str, float]:
        """The daemon's counters, from the ``counters`` query."""
        out: dict[str, float] = self._get("counters")["daemon"]
        return out

    def events(self) -> list[dict[str, Any]]:
        """The child's event history (``omnid query events``)."""
        out: list[dict[str, Any]] = self._get("events")
        return out

    # -- stop ---------------------------------------------------------------------------------

    def _stop_child(self) -> int | None:
        proc, self._proc = self._proc, None
        if proc is None:
            return None
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(_STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(_STOP_TIMEOUT_S)
                return -9
        return proc.returncode

    def close(self) -> None:
        """Close the buses (the child may hold a socketcand client), stop the child (SIGINT,
        then SIGKILL after 5 s), close the zenoh session."""
        if self.closed:
            return
        self._drain_captures(settle_s=self.settle_s)
        self.closed = True
        self._close_buses()
        code = self._stop_child()
        if self._session is not None:
            with contextlib.suppress(Exception):
                self._session.close()
            self._session = None
        output = self.output()
        if self._log is not None:
            self._log.close()
            self._log = None
        if code not in (None, 0):
            raise EmulatorError(f"omnid run ended with exit code {code}:\n{output[-3000:]}")
