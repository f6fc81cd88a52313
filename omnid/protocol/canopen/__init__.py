"""CANopen (CiA 301 / CiA 402) frame codecs and the EDS reader; pure, like all of protocol/.

The node behaviour that uses them lives in :mod:`omnid.nodes.cia402`.
"""

from omnid.protocol.canopen.cobid import (
    COB_ID_INVALID,
    COB_ID_NO_RTR,
    EMCY_BASE,
    HEARTBEAT_BASE,
    NMT_COB_ID,
    RPDO_BASES,
    SDO_RX_BASE,
    SDO_TX_BASE,
    SYNC_COB_ID,
    TPDO_BASES,
    NmtCommand,
    NmtState,
)
from omnid.protocol.canopen.datatypes import DataType
from omnid.protocol.canopen.eds import Access, EdsError, Entry, ObjectDictionary
from omnid.protocol.canopen.emcy import EmcyCode, ErrorRegister
from omnid.protocol.canopen.sdo import SdoAbort, SdoAbortCode

__all__ = [
    "COB_ID_INVALID",
    "COB_ID_NO_RTR",
    "EMCY_BASE",
    "HEARTBEAT_BASE",
    "NMT_COB_ID",
    "RPDO_BASES",
    "SDO_RX_BASE",
    "SDO_TX_BASE",
    "SYNC_COB_ID",
    "TPDO_BASES",
    "Access",
    "DataType",
    "EdsError",
    "EmcyCode",
    "Entry",
    "ErrorRegister",
    "NmtCommand",
    "NmtState",
    "ObjectDictionary",
    "SdoAbort",
    "SdoAbortCode",
]
