"""Every error path: refused frames are counted by reason, flagged where addressed, never raise."""

from __future__ import annotations

import random

import pytest

from omnid.nodes import NodeState
from omnid.protocol import CanFrame
from tests.nodes.nodes_rig import STATUS_REST, Rig

H = bytes.fromhex
CMD_ENABLE = H("00 00 00 00 01 00 00 00")
FLAGGED = H("01 08 00 00 c0 5d 19 00")  # DISABLED with the bad-frame flag


def _status_at_005(rig: Rig, can_id: int) -> bytes:
    rig.run_until(0.05)
    return rig.frames(can_id)[-1][1]


@pytest.mark.parametrize(
    ("frame", "counter", "flagged"),
    [
        (CanFrame(0x201, H("00 00 00 00 01 00 00")), "rejected_wrong_dlc", (1,)),
        (CanFrame(0x201, H("00 00 00 00 03 00 00 00")), "rejected_out_of_range", (1,)),  # mode 3
        (CanFrame(0x201, CMD_ENABLE, is_remote=True), "rejected_remote_frame", (1,)),
        (CanFrame(0x202, H("40 0d 03 00 01 00 00 00")), "command_speed_out_of_range", (2,)),
        (CanFrame(0x210, H("00 00 00 00 00 00 01")), "rejected_wrong_dlc", (1, 2, 3)),
        (CanFrame(0x603, H("40 01")), "rejected_wrong_dlc", (3,)),
        (CanFrame(0x000, b"", is_error=True), "rejected_error_frame", ()),
        (CanFrame(0x201, CMD_ENABLE, is_fd=True), "fd_ignored", ()),
        (CanFrame(0x123, CMD_ENABLE), "foreign", ()),
        (CanFrame(0x204, CMD_ENABLE), "foreign", ()),  # no node 4: not in the protocol
        (CanFrame(0x181, H("00") * 8), "rx_node_to_host", ()),  # a Feedback from someone else
        (CanFrame(0x12345, CMD_ENABLE, is_extended=True), "rejected_extended_id", ()),
    ],
)
def test_refused_frames_are_counted_and_flagged(
    rig: Rig, frame: CanFrame, counter: str, flagged: tuple[int, ...]
) -> None:
    rig.run_until(0.01)
    rig.bank.handle(frame, 0.01)
    assert rig.bank.counters[counter] == 1
    for n in (1, 2, 3):
        expected = FLAGGED if n in flagged else STATUS_REST
        assert _status_at_005(rig, 0x280 + n) == expected, f"node {n}"
    assert rig.bank.states() == {
        1: NodeState.DISABLED,
        2: NodeState.DISABLED,
        3: NodeState.DISABLED,
    }


def test_extended_id_equal_to_a_node_id_flags_that_node(rig: Rig) -> None:
    rig.run_until(0.01)
    out = rig.bank.handle(CanFrame(0x201, CMD_ENABLE, is_extended=True), 0.01)
    assert out == []
    assert rig.bank.counters["rejected_extended_id"] == 1
    assert rig.bank.states()[1] is NodeState.DISABLED  # never enables
    assert _status_at_005(rig, 0x281) == FLAGGED
    assert _status_at_005(rig, 0x282) == STATUS_REST


def test_speed_beyond_the_limit_does_not_enable(rig: Rig) -> None:
    # 20,000.0 rpm = 200000 (0.1 rpm): inside the DBC range, above the 12,000 rpm firmware limit
    rig.send(0.01, 0x201, H("40 0d 03 00 01 00 00 00"))
    assert rig.bank.states()[1] is NodeState.DISABLED
    # a valid command after it works, and does not clear the latched flag
    rig.send(0.02, 0x201, CMD_ENABLE)
    assert _status_at_005(rig, 0x281) == H("02 08 00 00 c0 5d 19 00")


def test_commands_before_a_refused_one_keep_the_timeout_running(rig: Rig) -> None:
    rig.send(0.01, 0x201, CMD_ENABLE)
    for k in range(1, 12):  # DLC 7 commands every 10 ms do not refresh the timeout
        rig.send(0.01 + 0.01 * k, 0x201, CMD_ENABLE[:7])
    rig.run_until(0.15)
    assert rig.frames(0x281)[-1][1] == H("01 0a 00 00 c0 5d 19 00")  # timeout + bad frame


def test_ten_thousand_random_frames_never_raise_and_nodes_still_answer(rig: Rig) -> None:
    rng = random.Random(20261214)
    for k in range(10_000):
        n = rng.randrange(9)
        frame = CanFrame(
            rng.choice([rng.randrange(0x800), 0x201, 0x210, 0x601, 0x602, 0x080, 0x181]),
            bytes(rng.randrange(256) for _ in range(n)),
            is_extended=rng.random() < 0.05,
            is_remote=rng.random() < 0.05,
            is_error=rng.random() < 0.02,
            is_fd=rng.random() < 0.02,
        )
        rig.bank.handle(frame, 0.01 + k * 1e-6)
    c = rig.bank.counters
    assert c["rx"] == 10_000
    rig.send(0.03, 0x601, H("23 20 00 00 00 00 00 00"))  # clear whatever the noise did
    out = rig.send(0.031, 0x601, H("40 14 00 00 00 00 00 00"))
    assert [bytes(f.data) for f in out] == [H("43 14 00 00 00 00 c8 41")]


def test_inject_fault_rejects_unknown_node_and_kind(rig: Rig) -> None:
    with pytest.raises(ValueError, match="no node 4"):
        rig.bank.inject_fault(4, "controller")
    with pytest.raises(ValueError):
        rig.bank.inject_fault(1, "gremlins")


def test_encoder_and_open_circuit_injection(rig: Rig) -> None:
    rig.bank.inject_fault(2, "encoder_stuck")
    rig.bank.inject_fault(3, "open_circuit")
    assert bool(rig.robots.encoder_stuck[0, 1]) and bool(rig.robots.open_circuit[0, 2])
    rig.run_until(0.05)
    assert rig.frames(0x282)[-1][1] == H("01 20 00 00 c0 5d 19 00")  # encoder fault flag
    rig.bank.clear_fault(2)
    rig.bank.clear_fault(3)
    rig.run_until(0.1)
    assert rig.frames(0x282)[-1][1] == STATUS_REST  # live flag follows the condition
    assert not rig.robots.open_circuit[0, 2]
