"""The kicker board's CANopen object dictionary, as EDS text (``omnid/protocol/kicker.eds``).

The shipped file is this module's output (a test keeps them in sync); regenerate it with
``python -m omnid.protocol.canopen.kicker_eds > omnid/protocol/kicker.eds``. Pure module.

Objects beyond CiA 301: 0x2000 the kick command (pulse in 0.01 ms, mode 0 none / 1 flat /
2 chip, charger on, rolling counter: writing the counter issues the command), 0x2001 the
status (capacitor voltage in 0.01 V, flags bit 0 charging / 1 ready / 2 ball on the plate,
kick count, error flags, last counter), 0x2002 clear errors (write 1). RPDO1 maps the
command, TPDO1 (event timer 10 ms) the status.
"""

from __future__ import annotations

U8, U16, U32 = 0x0005, 0x0006, 0x0007


def _var(index: int, name: str, dt: int, access: str, default: str, pdo: bool = False) -> str:
    return (
        f"[{index:X}]\nParameterName={name}\nObjectType=0x7\nDataType=0x{dt:04X}\n"
        f"AccessType={access}\nDefaultValue={default}\nPDOMapping={int(pdo)}\n\n"
    )


def _record(index: int, name: str, subs: list[tuple[str, int, str, str, bool, str]]) -> str:
    """A record: sub 0 (highest sub-index) then ``(name, type, access, default, pdo, limits)``."""
    out = f"[{index:X}]\nParameterName={name}\nObjectType=0x9\nSubNumber={len(subs) + 1}\n\n"
    out += (
        f"[{index:X}sub0]\nParameterName=Highest sub-index supported\nObjectType=0x7\n"
        f"DataType=0x0005\nAccessType=ro\nDefaultValue={len(subs)}\nPDOMapping=0\n\n"
    )
    for sub, (sub_name, dt, access, default, pdo, limits) in enumerate(subs, start=1):
        out += (
            f"[{index:X}sub{sub:X}]\nParameterName={sub_name}\nObjectType=0x7\n"
            f"DataType=0x{dt:04X}\nAccessType={access}\nDefaultValue={default}\n"
            f"PDOMapping={int(pdo)}\n{limits}\n"
        )
    return out


def _mapping(index: int, name: str, entries: list[int]) -> str:
    out = f"[{index:X}]\nParameterName={name}\nObjectType=0x9\nSubNumber=9\n\n"
    out += (
        f"[{index:X}sub0]\nParameterName=Number of mapped objects\nObjectType=0x7\n"
        f"DataType=0x0005\nAccessType=rw\nDefaultValue={len(entries)}\nPDOMapping=0\n"
        "LowLimit=0\nHighLimit=8\n\n"
    )
    for sub in range(1, 9):
        value = entries[sub - 1] if sub <= len(entries) else 0
        out += (
            f"[{index:X}sub{sub:X}]\nParameterName=Mapped object {sub}\nObjectType=0x7\n"
            f"DataType=0x0007\nAccessType=rw\nDefaultValue=0x{value:08X}\nPDOMapping=0\n\n"
        )
    return out


def _comm(index: int, name: str, cob: str, transmit: bool, event_ms: int) -> str:
    subs = [
        ("COB-ID", U32, "rw", cob, False, ""),
        ("Transmission type", U8, "rw", "254" if transmit else "255", False, ""),
    ]
    if transmit:
        subs.append(("Inhibit time", U16, "rw", "0", False, ""))
    out = f"[{index:X}]\nParameterName={name}\nObjectType=0x9\nSubNumber={len(subs) + 2}\n\n"
    out += (
        f"[{index:X}sub0]\nParameterName=Highest sub-index supported\nObjectType=0x7\n"
        "DataType=0x0005\nAccessType=ro\nDefaultValue=5\nPDOMapping=0\n\n"
    )
    for sub, (sub_name, dt, access, default, _pdo, _lim) in enumerate(subs, start=1):
        out += (
            f"[{index:X}sub{sub:X}]\nParameterName={sub_name}\nObjectType=0x7\n"
            f"DataType=0x{dt:04X}\nAccessType={access}\nDefaultValue={default}\nPDOMapping=0\n\n"
        )
    out += (
        f"[{index:X}sub5]\nParameterName=Event timer\nObjectType=0x7\nDataType=0x0006\n"
        f"AccessType=rw\nDefaultValue={event_ms}\nPDOMapping=0\nUnit=ms\n\n"
    )
    return out


def _map_entry(index: int, sub: int, bits: int) -> int:
    return index << 16 | sub << 8 | bits


def eds_text() -> str:
    """The kicker board's EDS."""
    objects: list[tuple[int, str]] = [
        (0x1000, _var(0x1000, "Device type", U32, "ro", "0x00000000")),
        (0x1001, _var(0x1001, "Error register", U8, "ro", "0x00", pdo=True)),
        (0x1017, _var(0x1017, "Producer heartbeat time", U16, "rw", "100")),
        (
            0x1018,
            _record(
                0x1018,
                "Identity object",
                [
                    ("Vendor-ID", U32, "ro", "0x00000000", False, ""),
                    ("Product code", U32, "ro", "0x00004B49", False, ""),
                    ("Revision number", U32, "ro", "0x00010000", False, ""),
                    ("Serial number", U32, "ro", "$NODEID", False, ""),
                ],
            ),
        ),
    ]
    for k in range(4):
        cob = "$NODEID+0x200" if k == 0 else f"0x80000000+$NODEID+0x{0x300 + 0x100 * (k - 1):X}"
        objects.append(
            (0x1400 + k, _comm(0x1400 + k, f"RPDO{k + 1} communication parameter", cob, False, 0))
        )
    for k in range(4):
        entries = (
            [
                _map_entry(0x2000, 1, 16),
                _map_entry(0x2000, 2, 8),
                _map_entry(0x2000, 3, 8),
                _map_entry(0x2000, 4, 8),
            ]
            if k == 0
            else []
        )
        objects.append(
            (0x1600 + k, _mapping(0x1600 + k, f"RPDO{k + 1} mapping parameter", entries))
        )
    for k in range(4):
        cob = "$NODEID+0x180" if k == 0 else f"0x80000000+$NODEID+0x{0x280 + 0x100 * (k - 1):X}"
        objects.append(
            (
                0x1800 + k,
                _comm(
                    0x1800 + k,
                    f"TPDO{k + 1} communication parameter",
                    cob,
                    True,
                    10 if k == 0 else 0,
                ),
            )
        )
    for k in range(4):
        entries = (
            [
                _map_entry(0x2001, 1, 16),
                _map_entry(0x2001, 2, 8),
                _map_entry(0x2001, 3, 8),
                _map_entry(0x2001, 4, 8),
                _map_entry(0x2001, 5, 8),
            ]
            if k == 0
            else []
        )
        objects.append(
            (0x1A00 + k, _mapping(0x1A00 + k, f"TPDO{k + 1} mapping parameter", entries))
        )
    manufacturer = [
        (
            0x2000,
            _record(
                0x2000,
                "Kick command",
                [
                    (
                        "Pulse duration (0.01 ms)",
                        U16,
                        "rw",
                        "0",
                        True,
                        "LowLimit=0\nHighLimit=1000\n",
                    ),
                    ("Mode", U8, "rw", "0", True, "LowLimit=0\nHighLimit=2\n"),
                    ("Charge", U8, "rw", "1", True, "LowLimit=0\nHighLimit=1\n"),
                    ("Counter", U8, "rw", "0", True, ""),
                ],
            ),
        ),
        (
            0x2001,
            _record(
                0x2001,
                "Kicker status",
                [
                    ("Capacitor voltage (0.01 V)", U16, "ro", "0", True, ""),
                    ("Flags", U8, "ro", "0", True, ""),
                    ("Kick count", U8, "ro", "0", True, ""),
                    ("Errors", U8, "ro", "0", True, ""),
                    ("Last counter", U8, "ro", "0", True, ""),
                ],
            ),
        ),
        (0x2002, _var(0x2002, "Clear errors", U8, "rw", "0")),
    ]
    head = (
        "; omnid kicker board as a CANopen (CiA 301) slave; generated by "
        "omnid/protocol/canopen/kicker_eds.py (docs/field.md).\n\n"
        "[FileInfo]\nFileName=kicker.eds\nFileVersion=1\nFileRevision=0\nEDSVersion=4.0\n"
        "Description=omnid emulated kicker board\nCreatedBy=omnid\n\n"
        "[DeviceInfo]\nVendorName=omnid\nVendorNumber=0x00000000\nProductName=omnid kicker board\n"
        "ProductNumber=0x00004B49\nRevisionNumber=0x00010000\nBaudRate_125=1\nBaudRate_250=1\n"
        "BaudRate_500=1\nBaudRate_1000=1\nSimpleBootUpMaster=0\nSimpleBootUpSlave=1\n"
        "Granularity=8\nDynamicChannelsSupported=0\nGroupMessaging=0\nNrOfRXPDO=4\nNrOfTXPDO=4\n"
        "LSS_Supported=0\n\n"
        "[DummyUsage]\nDummy0001=0\nDummy0002=0\nDummy0003=0\nDummy0004=0\nDummy0005=0\n"
        "Dummy0006=0\nDummy0007=0\n\n"
    )
    mandatory = [0x1000, 0x1001, 0x1018]
    optional = [i for i, _ in objects if i not in mandatory]
    lists = "[MandatoryObjects]\nSupportedObjects=3\n" + "".join(
        f"{n}=0x{i:04X}\n" for n, i in enumerate(mandatory, start=1)
    )
    lists += f"\n[OptionalObjects]\nSupportedObjects={len(optional)}\n" + "".join(
        f"{n}=0x{i:04X}\n" for n, i in enumerate(optional, start=1)
    )
    lists += f"\n[ManufacturerObjects]\nSupportedObjects={len(manufacturer)}\n" + "".join(
        f"{n}=0x{i:04X}\n" for n, (i, _) in enumerate(manufacturer, start=1)
    )
    body = "".join(text for _, text in objects) + "".join(text for _, text in manufacturer)
    return head + lists + "\n" + body


if __name__ == "__main__":
    print(eds_text(), end="")
