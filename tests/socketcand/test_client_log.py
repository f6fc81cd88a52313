"""python-can's socketcand client logs ``Got incomplete message`` at every read that ends inside
a frame line: omnid's own buses (``BusSpec.open``) silence that line, not the client's others."""

from __future__ import annotations

import logging

import pytest

from omnid.daemon import busio
from omnid.daemon.busio import SOCKETCAND_CLIENT_LOGGER, BusSpec
from tests.socketcand.socketcand_harness import collect, served

INCOMPLETE = "Got incomplete message => waiting for more data"


def client_warnings(caplog: pytest.LogCaptureFixture) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.name == SOCKETCAND_CLIENT_LOGGER]


def test_a_socketcand_bus_of_omnid_drops_only_the_incomplete_line(
    channel: str, caplog: pytest.LogCaptureFixture
) -> None:
    client_log = logging.getLogger(SOCKETCAND_CLIENT_LOGGER)
    client_log.removeFilter(busio._NO_INCOMPLETE)  # as in a fresh process
    client_log.warning(INCOMPLETE)
    assert client_warnings(caplog) == [INCOMPLETE]
    caplog.clear()
    with served(channel) as s:
        spec = BusSpec("socketcand", channel, {"host": "127.0.0.1", "port": s.port})
        with spec.open() as bus:
            assert collect(bus, 0.3)  # the bus works: frames arrive
    client_log.warning(INCOMPLETE)
    client_log.warning("Invalid Frame: < frame >")
    assert client_warnings(caplog) == ["Invalid Frame: < frame >"]
    assert client_log.filters.count(busio._NO_INCOMPLETE) == 1
