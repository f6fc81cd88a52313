"""Bad input on every COB-ID of the nodes: no crash, the right refusal, the nodes keep answering."""

from __future__ import annotations

import random

from tests.cia402.cia402_rig import Rig, h

NODE_IDS = [0x000, 0x080, 0x081, 0x181, 0x201, 0x301, 0x581, 0x601, 0x602, 0x603, 0x701, 0x77F]


def test_random_flood_on_the_nodes_ids(rig: Rig) -> None:
    rng = random.Random(11)
    rig.start()
    for k in range(20000):
        can_id = rng.choice(NODE_IDS)
        if can_id == 0x000 and rng.random() < 0.9:
            continue  # keep most NMT noise out: a stop or reset is legal and would end the test
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(9)))
        rig.send(can_id, data)
        if k % 50 == 0:
            rig.tick()
    assert rig.bank.counters.get("handler_errors", 0) == 0
    rig.send(0x000, "01 00")
    rig.send(0x000, "82 00")  # reset communication: default PDOs and heartbeat back
    for node in (1, 2, 3):
        assert rig.sdo(node, "40 00 10 00 00 00 00 00") == h("43 00 10 00 92 01 02 00")
    rig.start()
    assert sorted(i for i, _ in rig.sync()) == [0x181, 0x182, 0x183, 0x281, 0x282, 0x283]


def test_remapping_while_operational(rig: Rig) -> None:
    rig.start()
    # a valid PDO keeps its mapping; invalidating it first works while operational too
    assert rig.sdo(1, "2F 00 1A 00 00 00 00 00") == h("80 00 1A 00 22 00 00 08")
    assert rig.sdo(1, "23 00 18 01 81 01 00 C0") == h("60 00 18 01 00 00 00 00")
    assert 0x181 not in dict(rig.sync())
    assert rig.sdo(1, "2F 00 1A 00 00 00 00 00") == h("60 00 1A 00 00 00 00 00")
    assert rig.sdo(1, "23 00 1A 01 20 00 64 60") == h("60 00 1A 01 00 00 00 00")
    assert rig.sdo(1, "2F 00 1A 00 01 00 00 00") == h("60 00 1A 00 00 00 00 00")
    assert rig.sdo(1, "23 00 18 01 81 01 00 40") == h("60 00 18 01 00 00 00 00")
    assert dict(rig.sync())[0x181] == h("00 00 00 00")


def test_abandoned_transfer_then_a_new_one(rig: Rig) -> None:
    assert rig.sdo(1, "21 17 10 00 02 00 00 00") == h("60 17 10 00 00 00 00 00")
    # the client starts over without finishing: the new request replaces the transfer
    assert rig.sdo(1, "40 17 10 00 00 00 00 00") == h("4B 17 10 00 64 00 00 00")
    assert rig.sdo(1, "0B 2C 01 00 00 00 00 00") == h("80 00 00 00 01 00 04 05")
