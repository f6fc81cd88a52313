"""The CANopen CiA 301 / CiA 402 profile: each wheel's controller as a standard servo drive.

``omnid run --profile cia402``. The object dictionary is the shipped EDS
(``omnid/protocol/cia402.eds``); frame codecs are in :mod:`omnid.protocol.canopen`.
"""

from omnid.nodes.cia402.bank import Cia402Bank
from omnid.nodes.cia402.node import Cia402Node
from omnid.nodes.cia402.params import Cia402Params

__all__ = ["Cia402Bank", "Cia402Node", "Cia402Params"]
