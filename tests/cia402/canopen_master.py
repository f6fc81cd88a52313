"""A CANopen master for the tests, written the way ``canopen`` library users write one.

Three ``BaseNode402`` drives from the shipped EDS; ``start()`` boots them (reset, wait for the
boot-up), sets NMT operational, runs SYNC at 1 kHz and enables the drives in profile velocity.
``drive_to_x`` is a small position loop on odometry from the drives' position actual values.
"""

from __future__ import annotations

import concurrent.futures
import math
import os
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
RADPS_TO_RPM = 60.0 / (2.0 * math.pi)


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
            node.TIMEOUT_SWITCH_STATE_SINGLE = node.TIMEOUT_SWITCH_STATE_FINAL = 5.0
            node.TIMEOUT_CHECK_TPDO = 2.0
            node.TIMEOUT_SWITCH_OP_MODE = 5.0
            node.sdo.RESPONSE_TIMEOUT = SDO_TIMEOUT_S
            self.network.add_node(node)
            self.nodes.append(node)
        self.params = RobotParams()
        counts_per_rev = self.params.encoder.lines_per_rev * self.params.encoder.quadrature
        self.rad_per_count = 2.0 * math.pi / counts_per_rev
        self.syncing = False

    def close(self) -> None:
        self.stop_sync()
        self.network.disconnect()

    def set_cycle(self) -> None:
        """Write the communication cycle period 0x1006 of every node (lockstep: time per SYNC)."""
        for node in self.nodes:
            node.sdo[0x1006].raw = CYCLE_US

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
        if CYCLE_US != 1000:
            self.set_cycle()
        self.network.sync.start(SYNC_PERIOD_S)
        self.syncing = True

    def stop_sync(self) -> None:
        if self.syncing:
            self.network.sync.stop()
            self.syncing = False

    def enable(self, op_mode: str = "PROFILED VELOCITY") -> None:
        """Operational, SYNC, 402 state machine to operation enabled in ``op_mode``."""
        for node in self.nodes:
            node.nmt.state = "OPERATIONAL"
        self.start_sync()
        for node in self.nodes:
            node.setup_402_state_machine()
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
        """Drive along x to ``x_m`` on odometry (10 ms loop, wall time); returns the odometry."""
        # the drives ramp: profile acceleration/deceleration (rpm/s) for accel_mps2 along x
        rpm_per_mps = max(abs(r) for r in self.body_rpm(1.0))
        for node in self.nodes:
            node.sdo[0x6083].raw = round(accel_mps2 * rpm_per_mps)
            node.sdo[0x6084].raw = round(accel_mps2 * rpm_per_mps)
        odo = Odometry(self, self.positions())
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            odo.update(self.positions())
            remaining = x_m - odo.x_m
            # back up after an overshoot (a slow machine reacts late); done once at rest
            if abs(remaining) < 0.005 and self.at_rest():
                break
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
            time.sleep(0.01)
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
