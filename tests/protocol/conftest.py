"""Shared fixtures for the protocol tests: the default protocol and the custom 'acme' one."""

from __future__ import annotations

from pathlib import Path

import pytest

from omnid.config import load_config
from omnid.protocol import Protocol, ProtocolParams, load_default_protocol, load_protocol

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="session")
def proto() -> Protocol:
    return load_default_protocol()


def acme_params() -> ProtocolParams:
    """The acme role mapping, loaded through the real config loader from data/acme.toml."""
    cfg = load_config(
        preset=None, files=[DATA / "acme.toml"], env={}, sets=[f"protocol.dbc={DATA / 'acme.dbc'}"]
    )
    return cfg.build(ProtocolParams)


@pytest.fixture(scope="session")
def acme() -> Protocol:
    return load_protocol(acme_params())
