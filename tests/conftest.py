"""Fixtures every test folder may ask for: a free loopback endpoint for a zenoh session."""

from __future__ import annotations

import pytest

from omnid.testing.child import free_port


@pytest.fixture
def endpoint() -> str:
    """A free loopback endpoint for the daemon's zenoh session."""
    return f"tcp/127.0.0.1:{free_port()}"
