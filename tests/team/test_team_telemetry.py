"""Telemetry of a team: omnid/<name>/state, events, queries and control per robot; scenarios."""

from __future__ import annotations

import argparse
import json
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import zenoh

from omnid.cli import main
from omnid.config import ConfigError
from omnid.daemon.service import provider_service
from omnid.telemetry.client import decode_value
from omnid.telemetry.provider import TelemetryProvider
from omnid.telemetry.session import SessionSpec, open_session
from omnid.telemetry.team import TeamTelemetry
from tests.team.team_harness import TeamRun, drive, team_config


def _args(endpoint: str | None, scenario: Path | None = None) -> argparse.Namespace:
    return argparse.Namespace(
        robot=None,
        allow_control=True,
        scenario=scenario,
        no_telemetry=endpoint is None,
        zenoh_config=None,
        zenoh_listen=endpoint,
        zenoh_connect=None,
    )


def _get(session: zenoh.Session, selector: str, payload: Any = None) -> dict[str, Any]:
    kwargs: dict[str, Any] = {"timeout": 3.0}
    if payload is not None:
        kwargs["payload"] = json.dumps(payload).encode()
    out = {}
    for reply in session.get(selector, **kwargs):
        sample = reply.ok if reply.ok is not None else reply.err
        key = str(reply.ok.key_expr) if reply.ok is not None else f"error {selector}"
        out[key] = decode_value(sample)
    return out


def _alive(session: zenoh.Session) -> set[str]:
    replies = session.liveliness().get("omnid/*/alive", timeout=1.0)
    return {str(r.ok.key_expr) for r in replies if r.ok is not None}


def test_team_telemetry_keys_queries_and_control_per_robot(
    tmp_path: Path,
    new_channel: Callable[[], str],
    endpoint: str,
    capsys: pytest.CaptureFixture[str],
) -> None:
    ch_a, ch_b = new_channel(), new_channel()
    toml = f'[team.robots.a]\nchannel = "{ch_a}"\n[team.robots.b]\nchannel = "{ch_b}"\n'
    config = team_config(tmp_path, toml)
    service = provider_service(TelemetryProvider(), _args(endpoint), config)
    assert isinstance(service, TeamTelemetry)
    with TeamRun(config, [service]) as run, open_session(SessionSpec(connect=(endpoint,))) as c:
        deadline = time.monotonic() + 10
        while _alive(c) != {"omnid/a/alive", "omnid/b/alive"} and time.monotonic() < deadline:
            time.sleep(0.05)
        assert _alive(c) == {"omnid/a/alive", "omnid/b/alive"}
        run.step(ch_a, 20, {ch_a: drive()})
        states = _get(c, "omnid/*/state")
        moved = _get(c, "omnid/b/control/pose", {"x_m": 1.5, "y_m": -0.5, "heading_rad": 0.0})
        a, b = run.truth(0), run.truth(1)
        events_a = _get(c, "omnid/a/events")["omnid/a/events"]
        events_b = _get(c, "omnid/b/events")["omnid/b/events"]
        info_b = _get(c, "omnid/b/info")["omnid/b/info"]
        client = ["--preset", "none", "--zenoh-connect", endpoint]
        codes: list[int] = []
        watcher = threading.Thread(
            target=lambda: codes.append(main(["monitor", "--all", "--once", *client]))
        )
        watcher.start()
        while watcher.is_alive():  # lockstep: records are published as time advances
            run.step(ch_a, 1)
            time.sleep(0.01)
        monitor = capsys.readouterr().out
        assert codes == [0], monitor
        assert main(["query", "--robot", "b", "info", *client]) == 0
        query = capsys.readouterr().out
    assert "omnid monitor  robot a  daemon alive" in monitor
    assert "omnid monitor  robot b  daemon alive" in monitor
    assert '"robot": "b"' in query
    assert set(states) == {"omnid/a/state", "omnid/b/state"}
    assert states["omnid/a/state"]["wheels"]  # a record of robot a ...
    spin_a = [w["motor_radps"] for w in states["omnid/a/state"]["wheels"]]
    spin_b = [w["motor_radps"] for w in states["omnid/b/state"]["wheels"]]
    assert min(abs(v) for v in spin_a) > 1.0 and spin_b == [0.0, 0.0, 0.0]
    assert moved["omnid/b/control/pose"]["ok"] is True
    assert (b["x_m"], b["y_m"]) == (1.5, -0.5)
    assert abs(a["x_m"]) < 0.01 and abs(a["y_m"]) < 0.01  # spinning in place, not moved
    assert [e["control"] for e in events_b if e["kind"] == "control"] == ["pose"]
    assert not [e for e in events_a if e["kind"] == "control"]
    assert any(e["kind"] == "started" for e in events_a)  # daemon events reach every robot
    assert info_b["robot"] == "b"


def test_team_scenario_addresses_robots_by_name(
    tmp_path: Path, new_channel: Callable[[], str]
) -> None:
    ch_a, ch_b = new_channel(), new_channel()
    toml = f'[team.robots.a]\nchannel = "{ch_a}"\n[team.robots.b]\nchannel = "{ch_b}"\n'
    config = team_config(tmp_path, toml)
    scenario = tmp_path / "scenario.toml"
    scenario.write_text(
        "[[event]]\nt_s = 0.004\ncontrol = 'pose'\nrobot = 'b'\nx_m = 2.0\n"
        "[[event]]\nt_s = 0.002\ncontrol = 'pose'\ny_m = 3.0\n"
    )
    service = provider_service(TelemetryProvider(), _args(None, scenario), config)
    assert isinstance(service, TeamTelemetry)
    with TeamRun(config, [service]) as run:
        run.step(ch_a, 10)
        a, b = run.truth(0), run.truth(1)
    assert (a["x_m"], a["y_m"]) == (0.0, 3.0)  # only the event naming no robot
    assert (b["x_m"], b["y_m"]) == (2.0, 0.0)  # both, b's own last
    bad = tmp_path / "bad.toml"
    bad.write_text("[[event]]\nt_s = 0.0\ncontrol = 'pose'\nrobot = 'zz'\n")
    with pytest.raises(ConfigError, match="event 1: robot = 'zz': one of a, b"):
        provider_service(TelemetryProvider(), _args(None, bad), config)
