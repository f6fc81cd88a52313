"""CiA 301 / CiA 305 additions under the real ``canopen`` library: node guarding through its
``NmtMaster``, LSS through ``network.lss``, and the fault catalogue as the library sees it (SDO
aborts, timeouts, a toggle error; stale TPDOs) injected with the plugin's fault API."""

from __future__ import annotations

import concurrent.futures
import time

import pytest

canopen = pytest.importorskip("canopen")

from canopen.lss import LssError  # noqa: E402
from canopen.sdo import SdoAbortedError, SdoCommunicationError  # noqa: E402

from omnid.testing import Emulator  # noqa: E402
from tests.cia402.canopen_master import EDS, Master  # noqa: E402
from tests.cia402.test_cia402_master import EMCY_TIMEOUT_S, wait_sim  # noqa: E402


def test_node_guarding_and_a_life_guard_event(emu: Emulator, master: Master) -> None:
    node = master.nodes[0]
    node.sdo[0x1017].raw = 0  # guarding instead of the heartbeat (CiA 301: one or the other)
    node.sdo[0x100C].raw = 20  # guard time 20 ms
    node.sdo[0x100D].raw = 3  # life time 60 ms
    master.start_sync()  # lockstep: the SYNCs advance simulated time
    node.nmt.start_node_guarding(0.01)
    assert node.nmt.wait_for_heartbeat(5) == "PRE-OPERATIONAL"  # the guard answer, toggle masked
    node.nmt.state = "OPERATIONAL"
    assert master.wait_for_nmt(node, "OPERATIONAL") == "OPERATIONAL"
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        waiting = pool.submit(node.emcy.wait, 0x8130, EMCY_TIMEOUT_S)
        node.nmt.stop_node_guarding()  # the life time passes without an RTR
        emcy = waiting.result()
    assert emcy is not None and emcy.register == 0x11
    assert emu.counters()["node.life_guard_events"] == 1
    assert emu.ground_truth().wheels[0].state == "fault"  # 0x6007 = 1: fault signal


def test_lss_configure_store_and_the_wrong_state(emu: Emulator, master: Master) -> None:
    lss = master.network.lss
    lss.RESPONSE_TIMEOUT = 1.0
    with pytest.raises(LssError):  # waiting state: configure node-ID is ignored (no answer)
        lss.configure_node_id(10)
    assert emu.counters()["node.lss_wrong_state"] == 3
    assert lss.send_switch_state_selective(0, 0x402, 0x10000, 2)
    assert lss.inquire_node_id() == 2
    assert lss.inquire_lss_address(canopen.lss.CS_INQUIRE_PRODUCT_CODE) == 0x402
    assert lss.inquire_lss_address(canopen.lss.CS_INQUIRE_SERIAL_NUMBER) == 2
    with pytest.raises(LssError, match="LSS Error: 1"):
        lss.configure_node_id(0)  # out of range
    lss.configure_node_id(10)
    lss.store_configuration()
    lss.send_switch_state_global(lss.WAITING_STATE)
    moved = master.network.add_node(10, str(EDS))
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        booted = pool.submit(moved.nmt.wait_for_bootup, 10)
        time.sleep(0.05)
        master.nodes[1].nmt.send_command(0x82)  # reset communication: node-ID 10 takes effect
        booted.result()
    moved.sdo.RESPONSE_TIMEOUT = 1.0
    assert moved.sdo[0x1018][4].raw == 2  # the LSS address stays
    assert moved.sdo[0x1014].raw == 0x8A


def test_sdo_faults_as_the_client_sees_them(emu: Emulator, master: Master) -> None:
    node = master.nodes[0]
    emu.fault("sdo_abort", wheel=1, abort_code=0x0606_0000)
    with pytest.raises(SdoAbortedError) as err:
        node.sdo[0x1017].raw  # noqa: B018
    assert err.value.code == 0x0606_0000
    emu.clear_fault("sdo_abort", wheel=1)
    emu.fault("sdo_toggle", wheel=1)
    with pytest.raises(SdoCommunicationError, match="[Tt]oggle"):
        node.sdo[0x1008].raw  # noqa: B018  (segmented: the answer's toggle bit is wrong)
    emu.clear_fault("sdo_toggle", wheel=1)
    node.sdo.RESPONSE_TIMEOUT = 0.3
    emu.fault("sdo_drop", wheel=1)
    with pytest.raises(SdoCommunicationError, match="No SDO response"):
        node.sdo[0x1017].raw  # noqa: B018
    emu.clear_fault("sdo_drop", wheel=1)
    node.sdo.RESPONSE_TIMEOUT = 2.0
    emu.fault("sdo_delay", wheel=1, delay_s=0.05)
    master.start_sync()  # the delay is simulated time: SYNCs let it pass
    assert node.sdo[0x1017].raw == 100
    counters = emu.counters()
    assert counters["node.fault_sdo_abort"] == 1 and counters["node.fault_sdo_delay"] == 1
    kinds = [e.get("detail") for e in emu.events() if e.get("kind") == "inject"]
    assert "sdo_abort abort_code=0x6060000" in kinds and "sdo_toggle cleared" in kinds


def test_pdo_freeze_is_stale_values_in_the_tpdo_callbacks(emu: Emulator, master: Master) -> None:
    node = master.nodes[2]
    node.tpdo.read()
    master.enable()  # operational, SYNC, operation enabled in profile velocity
    emu.fault("pdo_freeze", wheel=3)
    seen: list[int] = []
    node.tpdo[1].add_callback(lambda m: seen.append(int(m["Velocity actual value"].raw)))
    node.rpdo[1]["Controlword"].raw = 0x000F
    node.rpdo[1]["Target velocity"].raw = 3000
    node.rpdo[1].transmit()
    wait_sim(emu, 0.3)
    assert abs(emu.ground_truth().wheels[2].motor_radps) > 100  # it moves (3000 rpm = 314 rad/s)
    stale = seen[5:]  # past the TPDOs that were on their way when the fault came
    assert len(stale) > 50 and set(stale) == {stale[0]} and abs(stale[0]) < 100, seen
    emu.clear_fault("pdo_freeze", wheel=3)
    deadline = time.monotonic() + 10.0
    while abs(seen[-1]) < 1000:  # fresh values again
        assert time.monotonic() < deadline, seen[-5:]
        wait_sim(emu, 0.01)
