"""The protocol layer's only file access: reading DBC text (the shipped one or a user's)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from omnid.protocol.codec import Protocol
from omnid.protocol.roles import ProtocolParams, RoleError

DEFAULT_DBC_NAME = "omnid.dbc"
CIA402_EDS_NAME = "cia402.eds"


def cia402_eds_text() -> str:
    """Text of the shipped ``omnid/protocol/cia402.eds`` (the CiA 402 object dictionary)."""
    return resources.files("omnid.protocol").joinpath(CIA402_EDS_NAME).read_text("utf-8")


def kicker_eds_text() -> str:
    """Text of the shipped ``omnid/protocol/kicker.eds`` (the CANopen kicker board)."""
    return resources.files("omnid.protocol").joinpath("kicker.eds").read_text("utf-8")


def default_dbc_text() -> str:
    """Text of the shipped ``omnid/protocol/omnid.dbc``."""
    return resources.files("omnid.protocol").joinpath(DEFAULT_DBC_NAME).read_text("utf-8")


def read_dbc_text(path: str | Path) -> str:
    """Text of the DBC at ``path``; a missing or unreadable file is a RoleError (protocol.dbc)."""
    try:
        return Path(path).expanduser().read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        reason = f"a readable DBC file ({exc.strerror})"
        raise RoleError("protocol.dbc", str(path), reason) from None


def load_default_protocol() -> Protocol:
    """The default protocol: shipped omnid.dbc with the default role mapping, offset 0."""
    return Protocol.from_dbc_text(default_dbc_text(), ProtocolParams(), 0, DEFAULT_DBC_NAME)


def load_kicker_protocol(params: ProtocolParams) -> Protocol:
    """The kicker board's messages of the configured DBC (none when it has no kicker frames)."""
    if params.dbc:
        text, name = read_dbc_text(params.dbc), Path(params.dbc).name
    else:
        text, name = default_dbc_text(), DEFAULT_DBC_NAME
    return Protocol.kicker_from_dbc_text(text, params, params.id_offset, name)


def load_protocol(params: ProtocolParams) -> Protocol:
    """The protocol a ``protocol`` config section describes (``dbc`` empty = omnid.dbc)."""
    if params.dbc:
        return Protocol.from_params(params, read_dbc_text(params.dbc), Path(params.dbc).name)
    return Protocol.from_params(params, default_dbc_text(), DEFAULT_DBC_NAME)
