"""process=True: ``omnid run`` as a child process, reached over socketcand (no kernel CAN here)
and zenoh on a free port."""

from __future__ import annotations

import pytest

from omnid.config import ConfigError
from omnid.telemetry.requests import ControlError
from omnid.testing import EmulatorError
from omnid.testing.factory import EmulatorFactory
from tests.testing.hil_helpers import command


def test_child_process_emulator_end_to_end(omnid_emulator: EmulatorFactory) -> None:
    emu = omnid_emulator(process=True, sets=["friction.mu_max=0.2"])
    assert emu.bus_kwargs["interface"] == "socketcand" and emu.zenoh_port != 7448
    assert emu.advance(0.1) == pytest.approx(0.1)
    with emu.open_bus() as bus, emu.capture() as cap:
        for counter in range(3):
            for node in (1, 2, 3):
                bus.send(command(node, 1000.0, counter))
            emu.advance(0.01)
    truth = emu.ground_truth()
    assert truth.t_s == pytest.approx(0.13)
    assert [w.state for w in truth.wheels] == ["enabled"] * 3
    # over socketcand frames reach the capture late (stamps are approximate): check order
    sent = cap.first("command", node=2)
    enabled = cap.first("status", node=2, where=lambda f: f.state == 2)
    assert 0.1 - 1e-9 <= sent.t_s <= enabled.t_s
    assert cap.count("command") == 9
    emu.fault("encoder_stuck", wheel=3)
    with pytest.raises(ControlError, match="wheel"):
        emu.fault("encoder_stuck", wheel=7)
    emu.advance(0.01)
    assert emu.ground_truth().wheels[2].errors & (1 << 5)
    assert emu.counters()["syncs"] == 140
    controls = [e for e in emu.events() if e["kind"].startswith("control")]
    assert [e["kind"] for e in controls] == ["control", "control_refused"]
    emu.close()
    assert emu.closed


def test_a_child_that_cannot_start_is_reported_with_its_output(
    omnid_emulator: EmulatorFactory,
) -> None:
    with pytest.raises(EmulatorError, match=r"(?s)did not start:.*nocan9"):
        omnid_emulator(process=True, interface="socketcan", channel="nocan9")


def test_a_bad_configuration_is_refused_before_any_child_starts(
    omnid_emulator: EmulatorFactory,
) -> None:
    with pytest.raises(ConfigError, match="friction.mu_max"):
        omnid_emulator(process=True, sets=["friction.mu_max=-1"])
