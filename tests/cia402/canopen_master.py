"""A CANopen master for the tests, written the way ``canopen`` library users write one.

Three ``BaseNode402`` drives from the shipped EDS; ``boot()`` resets them and waits for the
boot-ups, ``enable()`` sets NMT operational, runs the library's SYNC producer and enables the
drives in profile velocity. ``drive_to_x`` is a position loop on odometry from the drives'
position actual values that runs on the communication cycle, as a master that is the SYNC
producer runs its control: each cycle it sends the set points, then the SYNC, then waits for the
drives' synchronous TPDOs of that SYNC. Against omnid in lockstep that loop is exact: the same
frames give the same drive, however slow the machine (the vcan VM).
"""

from __future__ import annotations

import concurrent.futures
import math
import os
import threading
import time
from pathlib import Path

import canopen
import numpy as np
from canopen.profiles.p402 import BaseNode402

from omnid.physics import RobotParams
from omnid.physics.geometry import body_to_motor_radps, motor_to_body

EDS = Path(__file__).resolve().parents[2] / "omnid" / "protocol" / "cia402.eds"
#: wall period of the master's SYNC (each advances the lockstep robot 1 ms); a slow VM sets more
SYNC_PERIOD_S = float(os.environ.get("OMNID_CIA402_SYNC_PERIOD_S", "0.001"))
#: communication cycle period 0x1006 the master sets, us: robot time per SYNC in lockstep
CYCLE_US = int(os.environ.get("OMNID_CIA402_CYCLE_US", "1000"))
#: SDO answer timeout, s (the canopen library's default is 0.3 s)
SDO_TIMEOUT_S = float(os.environ.get("OMNID_CIA402_SDO_TIMEOUT_S", "1.0"))
#: how long BaseNode402 waits for each state change (the library's default is 0.8 s)
STATE_TIMEOUT_S = float(os.environ.get("OMNID_CIA402_STATE_TIMEOUT_S", "5.0"))
RADPS_TO_RPM = 60.0 / (2.0 * math.pi)
#: wall time without a TPDO after which the bus counts as quiet (lockstep: nothing moves)
QUIET_S = float(os.environ.get("OMNID_CIA402_QUIET_S", "0.3"))
#: how long one SYNC-stepped cycle may wait for its TPDOs (wall time)
CYCLE_TIMEOUT_S = float(os.environ.get("OMNID_CIA402_CYCLE_TIMEOUT_S", "10"))


class TpdoCounter:
    """Counts the TPDOs received on some maps (callbacks on the network's notifier thread)."""

    def __init__(self, maps: list[canopen.pdo.PdoMap]) -> None:
        self._changed = threading.Condition()
        self.count = 0
        for pdo_map in maps:
            pdo_map.add_callback(self._received)

    def _received(self, _map: canopen.pdo.PdoMap) -> None:
        with self._changed:
            self.count += 1
            self._changed.notify_all()

    def wait_beyond(self, count: int, timeout_s: float) -> bool:
        """Whether the count passes ``count`` within ``timeout_s``."""
        with self._changed:
            return self._changed.wait_for(lambda: self.count >= count, timeout_s)

    def wait_quiet(self, quiet_s: float) -> None:
        """Return once no TPDO has arrived for ``quiet_s``."""
        with self._changed:
            seen = -1
            while self.count != seen:
                seen = self.count
                self._changed.wait(quiet_s)


class Master:
    """The network, three drives and the robot's geometry (for kinematics and odometry)."""

    def __init__(
        self, bus_kwargs: dict[str, object], node_ids: tuple[int, ...] = (1, 2, 3)
    ) -> None:
        self.network = canopen.Network()
        self.network.connect(**bus_kwargs)
        self.nodes: list[BaseNode402] = []
        for node_id in node_ids:
            node = BaseNode402(node_id, str(EDS))
            # a loaded CI machine: more time for each state change than the library's default
            node.TIMEOUT_SWITCH_STATE_SINGLE = node.TIMEOUT_SWITCH_STATE_FINAL = STATE_TIMEOUT_S
            node.TIMEOUT_CHECK_TPDO = STATE_TIMEOUT_S / 2.5
            node.TIMEOUT_SWITCH_OP_MODE = STATE_TIMEOUT_S
            node.sdo.RESPONSE_TIMEOUT = SDO_TIMEOUT_S
            self.network.add_node(node)
            self.nodes.append(node)
        self.params = RobotParams()
        counts_per_rev = self.params.encoder.lines_per_rev * self.params.encoder.quadrature
        self.rad_per_count = 2.0 * math.pi / counts_per_rev
        self.syncing = False
        #: the synchronous TPDOs of one cycle: TPDO1 and TPDO2 of every drive
        self.cycle_tpdos = TpdoCounter([m for n in self.nodes for m in (n.tpdo[1], n.tpdo[2])])
        self._producer: threading.Thread | None = None
        self._stop_producer = threading.Event()

    def close(self) -> None:
        self.stop_sync()
        self.network.disconnect()

    def set_cycle(self, cycle_us: int = CYCLE_US) -> None:
        """Write the communication cycle period 0x1006 of every node (lockstep: time per SYNC)."""
        for node in self.nodes:
            node.sdo[0x1006].raw = cycle_us

    def step(self, cycles: int = 1) -> None:
        """``cycles`` communication cycles: SYNC, then wait for the cycle's six TPDOs."""
        expected = 2 * len(self.nodes)
        for _ in range(cycles):
            target = self.cycle_tpdos.count + expected
            self.network.sync.transmit()
            if not self.cycle_tpdos.wait_beyond(target, CYCLE_TIMEOUT_S):
                raise TimeoutError(
                    f"{expected} TPDOs of a SYNC did not arrive within {CYCLE_TIMEOUT_S} s"
                )

    def start_stepping(self, cycle_us: int) -> None:
        """From the library's SYNC producer to :meth:`step`: stop it, let the bus go quiet."""
        self.stop_sync()
        self.cycle_tpdos.wait_quiet(QUIET_S)
        self.set_cycle(cycle_us)

    def boot(self, timeout_s: float = 10.0) -> None:
        """NMT reset node (all) and wait for each boot-up (listening before the reset)."""
        with concurrent.futures.ThreadPoolExecutor(len(self.nodes)) as pool:
            waits = [pool.submit(n.nmt.wait_for_bootup, timeout_s) for n in self.nodes]
            time.sleep(0.05)
            self.network.nmt.send_command(0x81)
            for w in waits:
                w.result()

    def wait_for_nmt(self, node: BaseNode402, state: str, timeout_s: float = 10.0) -> str:
        """The NMT state of the first heartbeat showing ``state`` (or the last one seen)."""
        deadline = time.monotonic() + timeout_s
        seen = node.nmt.wait_for_heartbeat(timeout_s)
        while seen != state and time.monotonic() < deadline:
            seen = node.nmt.wait_for_heartbeat(timeout_s)
        return str(seen)

    def start_sync(self) -> None:
        """A SYNC producer (the library's ``network.sync.transmit``) at most every
        :data:`SYNC_PERIOD_S`, paced by the drives: while their TPDOs answer the SYNCs, each
        SYNC waits for the last one's. The library's own producer (``network.sync.start``) is
        fixed-rate: a loaded machine's in-process daemon, sharing the GIL with the library's
        TPDO handling, falls behind it, the SYNCs queue up and SDO answers time out."""
        if CYCLE_US != 1000:
            self.set_cycle()
        self._stop_producer.clear()
        self._producer = threading.Thread(target=self._produce, name="paced-sync", daemon=True)
        self._producer.start()
        self.syncing = True

    def _produce(self) -> None:
        expected = 2 * len(self.nodes)
        counter = self.cycle_tpdos
        paced = False  #: the drives answer the SYNCs: each waits for the last one's TPDOs
        next_t = time.monotonic()
        while not self._stop_producer.is_set():
            before = counter.count
            self.network.sync.transmit()
            if paced:
                paced = counter.wait_beyond(before + expected, CYCLE_TIMEOUT_S)
            elif counter.count > before or counter.wait_beyond(before + 1, 0.0):
                # the first TPDOs: let the SYNCs sent so far be answered, then pace
                counter.wait_quiet(min(QUIET_S, 0.1))
                paced = True
            next_t = max(next_t + SYNC_PERIOD_S, time.monotonic())
            self._stop_producer.wait(max(0.0, next_t - time.monotonic()))

    def stop_sync(self) -> None:
        if self.syncing:
            self._stop_producer.set()
            if self._producer is not None:
                self._producer.join()
                self._producer = None
            self.network.sync.stop()  # a caller may have started the library's own producer
            self.syncing = False

    def enable(self, op_mode: str = "PROFILED VELOCITY") -> None:
        """Operational, the PDO set-up read (from here the TPDOs are heard, so the SYNCs are
        paced by them), SYNC, 402 state machine to operation enabled in ``op_mode``."""
        for node in self.nodes:
            node.nmt.state = "OPERATIONAL"
        for node in self.nodes:
            node.setup_402_state_machine()
        self.start_sync()
        for node in self.nodes:
            node.op_mode = op_mode
            node.state = "OPERATION ENABLED"

    def set_rpm(self, rpms: list[float]) -> None:
        """Target velocities through RPDO1 (controlword stays enable operation)."""
        for node, rpm in zip(self.nodes, rpms, strict=True):
            node.rpdo[1]["Controlword"].raw = 0x000F
            node.rpdo[1]["Target velocity"].raw = round(rpm)
            node.rpdo[1].transmit()

    def body_rpm(self, vx_mps: float, vy_mps: float = 0.0, omega_radps: float = 0.0) -> list[float]:
        """Motor set speeds (rpm) for a body velocity."""
        motor = body_to_motor_radps(self.params, vx_mps, vy_mps, omega_radps)
        return [float(m) * RADPS_TO_RPM for m in motor]

    def at_rest(self) -> bool:
        """Every drive reports speed zero (statusword bit 12, profile velocity) in TPDO1."""
        return all(int(n.tpdo[1]["Statusword"].raw) & 0x1000 for n in self.nodes)

    def positions(self) -> list[int]:
        return [int(n.tpdo[2]["Position actual value"].raw) for n in self.nodes]

    def drive_to_x(
        self, x_m: float, speed_mps: float = 0.5, accel_mps2: float = 0.3, timeout_s: float = 60.0
    ) -> Odometry:
        """Drive along x to ``x_m`` on odometry, one control step per SYNC (:meth:`step`).

        Call :meth:`start_stepping` first. Ends at rest at the goal or when ``timeout_s`` of
        robot time (cycles x 0x1006) have passed; returns the odometry.
        """
        # the drives ramp: profile acceleration/deceleration (rpm/s) for accel_mps2 along x
        rpm_per_mps = max(abs(r) for r in self.body_rpm(1.0))
        for node in self.nodes:
            node.sdo[0x6083].raw = round(accel_mps2 * rpm_per_mps)
            node.sdo[0x6084].raw = round(accel_mps2 * rpm_per_mps)
        self.step()
        odo = Odometry(self, self.positions())
        cycle_s = int(self.nodes[0].sdo[0x1006].raw) * 1e-6
        for _ in range(round(timeout_s / cycle_s)):
            odo.update(self.positions())
            remaining = x_m - odo.x_m
            if abs(remaining) < 0.005 and self.at_rest():
                break
            # the speed from which the drives' ramp stops at the goal; zero inside 2 mm
            v = math.copysign(
                min(speed_mps, math.sqrt(2.0 * accel_mps2 * abs(remaining))), remaining
            )
            if abs(remaining) < 0.002:
                v = 0.0
            # field-frame velocity (v, -2 y), heading held at 0, turned into the body frame
            c, s = math.cos(odo.heading_rad), math.sin(odo.heading_rad)
            vy_field = -2.0 * odo.y_m
            vx_body, vy_body = c * v + s * vy_field, -s * v + c * vy_field
            self.set_rpm(self.body_rpm(vx_body, vy_body, -2.0 * odo.heading_rad))
            self.step()
        self.set_rpm([0.0, 0.0, 0.0])
        return odo


class Odometry:
    """Pose in the field from the drives' position actual values (no slip assumed)."""

    def __init__(self, master: Master, counts: list[int]) -> None:
        self.master = master
        self.counts = counts
        self.x_m = self.y_m = self.heading_rad = 0.0

    def update(self, counts: list[int]) -> None:
        m = self.master
        angles = [(c - c0) * m.rad_per_count for c, c0 in zip(counts, self.counts, strict=True)]
        self.counts = counts
        dx, dy, dtheta = (float(v) for v in motor_to_body(m.params, np.array(angles)))
        mid = self.heading_rad + dtheta / 2.0
        self.x_m += dx * math.cos(mid) - dy * math.sin(mid)
        self.y_m += dx * math.sin(mid) + dy * math.cos(mid)
        self.heading_rad += dtheta
