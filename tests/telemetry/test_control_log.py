"""Log levels of control requests: applied is INFO (also an event), refused is WARNING."""

from __future__ import annotations

import logging

import pytest

from omnid.telemetry.requests import ControlError
from tests.telemetry.telemetry_harness import running, telemetry_service

LOGGER = "omnid.telemetry.service"


def records(caplog: pytest.LogCaptureFixture) -> list[tuple[int, str]]:
    return [(r.levelno, r.getMessage()) for r in caplog.records if r.name == LOGGER]


async def test_applied_control_logs_info_refused_logs_warning(
    caplog: pytest.LogCaptureFixture,
) -> None:
    service = telemetry_service(None, allow_control=True)
    caplog.set_level(logging.INFO, logger=LOGGER)
    async with running(service):
        service.control("pose", {"x_m": 1.0})
        with pytest.raises(ControlError):
            service.control("friction", {"mu_max": -1})
    logged = records(caplog)
    assert (
        logging.INFO,
        "zenoh pose at t = 0.000000 s: {'control': 'pose', 'x_m': 1.0, "
        "'y_m': 0.0, 'heading_rad': 0.0}",
    ) in logged
    refused = [(lvl, msg) for lvl, msg in logged if "refused" in msg]
    assert [lvl for lvl, _ in refused] == [logging.WARNING]
    assert refused[0][1].startswith("zenoh friction refused: friction.mu_max = -1")
    assert not [m for lvl, m in logged if lvl >= logging.ERROR]
    assert [e["kind"] for e in service.events if e["kind"].startswith("control")] == [
        "control",
        "control_refused",
    ]


async def test_control_while_disabled_is_a_warning(caplog: pytest.LogCaptureFixture) -> None:
    service = telemetry_service(None)
    async with running(service):
        with pytest.raises(ControlError, match="control is disabled"):
            service.control("pose", {"x_m": 1.0})
    logged = records(caplog)
    assert len(logged) == 1 and logged[0][0] == logging.WARNING
    assert "zenoh pose refused: control is disabled" in logged[0][1]
