"""The telemetry service inside a real daemon (lockstep, virtual CAN bus, zenoh on loopback)."""

from __future__ import annotations

import asyncio
import json
import math

import zenoh

from omnid.physics import RobotParams, body_to_motor_radps
from tests.telemetry.telemetry_harness import ask, running, telemetry_service, wait_alive, wait_for


async def test_state_published_and_queried_after_motion(
    endpoint: str, client: zenoh.Session
) -> None:
    received: list[dict] = []
    sub = client.declare_subscriber(
        "omnid/robot1/state", lambda s: received.append(json.loads(s.payload.to_bytes()))
    )
    # the lockstep drive makes its 100 records faster than wall time: a queue for all of them,
    # so that what arrives does not depend on how loaded the machine is (the default queue of 8
    # drops the oldest, as test_plumbing checks)
    service = telemetry_service(endpoint, queue_length=256)
    async with running(service) as h:
        await wait_alive(client)
        before = (await ask(client, "omnid/robot1/state"))[0]
        assert before[0] == "omnid/robot1/state" and before[2]
        assert before[1]["pose"]["x_m"] == 0.0
        # drive forward (+x in the robot frame) at 0.5 m/s for 1 s of simulation time
        motor = tuple(float(v) for v in body_to_motor_radps(RobotParams(), 0.5, 0.0, 0.0))
        await h.drive(motor, 100)
        key, state, ok = (await ask(client, "omnid/robot1/state"))[0]
        assert ok
        assert state["t_s"] > 0.9
        assert state["pose"]["x_m"] > 0.2, state["pose"]
        # mostly along +x (unequal wheel loads curve it slightly, as in the paper)
        assert abs(state["pose"]["y_m"]) < 0.2 * state["pose"]["x_m"]
        assert state["twist"]["vx_mps"] > 0.3
        assert [w["state"] for w in state["wheels"]] == ["enabled"] * 3
        # the published stream carries the same kind of record at about 100 Hz
        await asyncio.to_thread(wait_for, lambda: len(received) > 50, 30.0)
        assert service.telemetry_counters()["state_dropped"] == 0
    sub.undeclare()
    ts = [r["t_s"] for r in received]
    assert ts == sorted(ts)
    steps = [b - a for a, b in zip(ts, ts[1:], strict=False)]
    assert min(steps) > 0.009 and math.isclose(sorted(steps)[len(steps) // 2], 0.01, rel_tol=0.01)


async def test_wildcard_query_answers_every_key(endpoint: str, client: zenoh.Session) -> None:
    async with running(telemetry_service(endpoint)):
        await wait_alive(client)
        replies = await ask(client, "omnid/robot1/**")
    keys = sorted(k for k, _, ok in replies if ok)
    assert keys == [f"omnid/robot1/{k}" for k in ("counters", "events", "info", "params", "state")]
    info = next(v for k, v, _ in replies if k.endswith("/info"))
    assert info["robot"] == "robot1" and info["allow_control"] is False


async def test_control_off_is_refused_and_changes_nothing(
    endpoint: str, client: zenoh.Session
) -> None:
    async with running(telemetry_service(endpoint)) as h:
        await wait_alive(client)
        replies = await ask(client, "omnid/robot1/control/pose", {"x_m": 3.0})
        assert len(replies) == 1
        _, value, ok = replies[0]
        assert not ok and "control is disabled" in value["error"]
        replies = await ask(client, "omnid/robot1/control/friction", {"mu_max": 1.0})
        assert not replies[0][2]
        assert float(h.daemon.robots.x_m[0]) == 0.0
        assert h.daemon.robots.params(0).friction.mu_max == 0.25


async def test_control_on_applies_and_publishes_an_event(
    endpoint: str, client: zenoh.Session
) -> None:
    events: list[dict] = []
    sub = client.declare_subscriber(
        "omnid/robot1/events", lambda s: events.append(json.loads(s.payload.to_bytes()))
    )
    async with running(telemetry_service(endpoint, allow_control=True)) as h:
        await wait_alive(client)
        _, value, ok = (
            await ask(client, "omnid/robot1/control/pose", {"x_m": 1.5, "heading_rad": 0.5})
        )[0]
        assert ok and value["ok"] is True
        assert float(h.daemon.robots.x_m[0]) == 1.5
        assert float(h.daemon.robots.heading_rad[0]) == 0.5
        _, value, ok = (await ask(client, "omnid/robot1/control/friction", {"mu_max": 0.6}))[0]
        assert ok and h.daemon.robots.params(0).friction.mu_max == 0.6
        _, value, ok = (
            await ask(client, "omnid/robot1/control/fault", {"kind": "frame_drop", "rate": 0.25})
        )[0]
        assert ok and h.daemon.faults.drop_rate == 0.25
        _, value, ok = (
            await ask(client, "omnid/robot1/control/fault", {"kind": "open_circuit", "wheel": 2})
        )[0]
        assert ok and bool(h.daemon.robots.open_circuit[0, 1])
        _, value, ok = (await ask(client, "omnid/robot1/control/friction", {"mu_max": -1}))[0]
        assert not ok and "friction.mu_max = -1" in value["error"]
        assert h.daemon.robots.params(0).friction.mu_max == 0.6
        params = (await ask(client, "omnid/robot1/params"))[0][1]
        assert params["faults"] == {"frame_drop": 0.25, "open_circuit/2": True}
        await asyncio.to_thread(
            wait_for, lambda: len([e for e in events if e["kind"] == "control"]) >= 4
        )
    sub.undeclare()
    controls = [e for e in events if e["kind"] == "control"]
    assert [e["control"] for e in controls] == ["pose", "friction", "fault", "fault"]
    assert controls[0]["change"]["x_m"] == 1.5
    assert controls[2]["change"]["kind"] == "frame_drop"
    assert any(e["kind"] == "control_refused" for e in events)


async def test_wildcard_query_never_triggers_control(endpoint: str, client: zenoh.Session) -> None:
    async with running(telemetry_service(endpoint, allow_control=True)) as h:
        await wait_alive(client)
        await ask(client, "omnid/robot1/control/*", {"x_m": 9.0})
        await ask(client, "omnid/robot1/**", {"x_m": 9.0})
        assert float(h.daemon.robots.x_m[0]) == 0.0
