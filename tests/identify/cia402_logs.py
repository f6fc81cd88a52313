"""CiA 402 logs made by omnid itself: the ``canopen`` library's master drives the cia402 profile
(the in-process emulator, lockstep) and a second bus on the channel records every frame, as
``candump -L`` would on the robot.

In lockstep a SYNC advances the robot by the cycle period 0x1006, so the recording is stamped
with the robot's time, not the wall clock: a host frame (NMT, SYNC, RPDO, SDO request) at the
time the robot has when it arrives, a SYNC advancing it by the cycle in force (the master's
writes of 0x1006 followed), a drive's frame 1 us after the frame before it (its TPDOs follow
the SYNC that sampled them).
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import can
import numpy as np

from omnid.identify.synthetic import Manoeuvre, Noise, write_candump
from omnid.testing.factory import start_emulator
from omnid.testing.options import EmulatorOptions
from tests.cia402.canopen_master import Master

#: COB-ID function codes (cob & 0x780) the host sends: NMT, RPDO1-4, SDO requests
HOST_BASES = frozenset({0x000, 0x200, 0x300, 0x400, 0x500, 0x600})
SYNC = 0x080
#: the EDS default communication cycle period 0x1006, us
EDS_CYCLE_US = 1000
#: wall period of the SYNC producer while the drives are enabled, s
STATE_SYNC_PERIOD_S = 0.005
#: the default noise of the DBC logs: 20 mA current noise, 2 % of the drives' frames lost
NOISE = Noise()
#: a drive's frame follows the frame before it by this much, s
ANSWER_S = 1e-6


@dataclass(frozen=True)
class Cia402Run:
    """How the master drives: mode, cycle, the manoeuvre, and whether it remaps TPDO3."""

    manoeuvre: Manoeuvre
    op_mode: str = "CYCLIC SYNCHRONOUS VELOCITY"
    cycle_us: int = 5000
    remap_tpdo3: bool = True
    #: profile acceleration/deceleration 0x6083/0x6084 written by SDO (rpm/s); None: the EDS's
    profile_rpm_per_s: int | None = None


def record_cia402(sets: Sequence[str], run: Cia402Run, t0_s: float = 1.7e9) -> list[can.Message]:
    """Drive the cia402 profile with ``sets`` (``section.key=value``) through ``run``."""
    emu = start_emulator(EmulatorOptions(profile="cia402", sets=tuple(sets)))
    recorder = can.Bus(**emu.bus_kwargs)
    seen: list[can.Message] = []
    done = threading.Event()

    def pump() -> None:
        while not done.is_set():
            msg = recorder.recv(0.02)
            if msg is not None:
                seen.append(msg)

    thread = threading.Thread(target=pump, daemon=True)
    thread.start()
    master = Master(emu.bus_kwargs)
    try:
        master.boot()
        enable(master, run.op_mode)
        master.start_stepping(run.cycle_us)
        if run.remap_tpdo3:  # motor current (mA) and torque actual in TPDO3, by SDO
            for node in master.nodes:
                tpdo3 = node.tpdo[3]
                tpdo3.clear()
                tpdo3.add_variable(0x2004)
                tpdo3.add_variable(0x6077)
                tpdo3.trans_type = 1
                tpdo3.enabled = True
                tpdo3.save()
        if run.profile_rpm_per_s is not None:
            for node in master.nodes:
                node.sdo[0x6083].raw = run.profile_rpm_per_s
                node.sdo[0x6084].raw = run.profile_rpm_per_s
        cycle_s = run.cycle_us * 1e-6
        for j in range(round(run.manoeuvre.duration_s / cycle_s)):
            master.set_rpm(master.body_rpm(*run.manoeuvre.at(j * cycle_s)))
            master.step()
        master.set_rpm([0.0, 0.0, 0.0])
        master.step(10)
        master.cycle_tpdos.wait_quiet(0.1)
    finally:
        master.close()
        done.set()
        thread.join()
        recorder.shutdown()
        emu.close()
    return restamp(seen, master.nodes[0].id, t0_s)


def enable(master: Master, op_mode: str) -> None:
    """Operational, the PDO set-up read and the mode written by SDO (no time passes), then the
    state machine to operation enabled under a slow SYNC producer (its TPDOs show the states;
    a slow one keeps a loaded machine's emulator from falling behind the SYNCs)."""
    for node in master.nodes:
        node.nmt.state = "OPERATIONAL"
    for node in master.nodes:
        node.setup_402_state_machine()
        node.op_mode = op_mode
    master.network.sync.start(STATE_SYNC_PERIOD_S)
    master.syncing = True
    for node in master.nodes:
        node.state = "OPERATION ENABLED"


def restamp(messages: Sequence[can.Message], first_node: int, t0_s: float) -> list[can.Message]:
    """The recording on the lockstep robot's clock (see the module's docstring)."""
    t_s, cycle_s, last = 0.0, EDS_CYCLE_US * 1e-6, -1.0
    out = []
    for msg in messages:
        cob, data = msg.arbitration_id, bytes(msg.data)
        if cob == SYNC or cob & 0x780 in HOST_BASES:
            stamp = max(t_s, last)
            if cob == 0x600 + first_node and data[:4] == bytes([0x23, 0x06, 0x10, 0x00]):
                cycle_s = int.from_bytes(data[4:8], "little") * 1e-6  # 0x1006 written
            if cob == SYNC:
                t_s += cycle_s
        else:
            stamp = last + ANSWER_S
        last = stamp
        out.append(
            can.Message(
                timestamp=t0_s + stamp,
                arbitration_id=cob,
                is_extended_id=False,
                data=data,
                channel="can0",
            )
        )
    return out


def add_noise(messages: Sequence[can.Message], noise: Noise, remapped: bool) -> list[can.Message]:
    """The drives' frames as a real bus shows them: ``noise.drop_rate`` of them lost, and the
    motor current 0x2004 of the remapped TPDO3 (``remapped``) with ``noise.current_a`` of
    noise (the log's only analogue measurement; speeds and positions are the encoder's)."""
    rng = np.random.default_rng(noise.seed)
    out = []
    for msg in messages:
        cob = msg.arbitration_id
        if cob & 0x780 not in HOST_BASES and cob != SYNC and rng.uniform() < noise.drop_rate:
            continue
        data = bytes(msg.data)
        if remapped and cob & 0x780 == 0x380 and len(data) == 6:  # TPDO3: 0x2004, 0x6077
            ma = int.from_bytes(data[:4], "little", signed=True)
            ma += round(rng.normal(0.0, noise.current_a * 1e3))
            data = ma.to_bytes(4, "little", signed=True) + data[4:]
        out.append(
            can.Message(
                timestamp=msg.timestamp,
                arbitration_id=cob,
                is_extended_id=False,
                data=data,
                channel=msg.channel,
            )
        )
    return out


def write_cia402_log(
    folder: Path, name: str, sets: Sequence[str], run: Cia402Run, noise: Noise | None = NOISE
) -> Path:
    """Record ``run`` and write it as ``name``.log (candump -L), with ``noise`` (None: none)."""
    path = folder / f"{name}.log"
    messages = record_cia402(sets, run)
    if noise is not None:
        messages = add_noise(messages, noise, run.remap_tpdo3)
    write_candump(path, messages)
    return path
