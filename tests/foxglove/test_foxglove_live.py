"""omnid run's Foxglove bridge against a client speaking the Foxglove WebSocket protocol:
server info, advertised channels and schemas, subscribed messages matching the ground truth."""

from __future__ import annotations

import asyncio
import json
import math

import pytest

from tests.foxglove.foxglove_harness import SYNC_PERIOD_S, running, until
from tests.foxglove.foxglove_ws import FoxgloveClient, Received

TOPICS = {
    "/omnid/robot1/pose": ("foxglove.PoseInFrame", "protobuf"),
    "/tf": ("foxglove.FrameTransform", "protobuf"),
    "/omnid/robot1/scene": ("foxglove.SceneUpdate", "protobuf"),
    "/omnid/robot1/signals": ("omnid.Signals", "jsonschema"),
    "/omnid/robot1/log": ("foxglove.Log", "protobuf"),
    "/omnid/robot1/can": ("omnid.CanFrame", "jsonschema"),
}
SYNCS = 40  # 0.4 s of simulation time


def _of(messages: list[Received], topic: str) -> list[Received]:
    return [m for m in messages if m.topic == topic]


async def _drive_and_collect(h, client: FoxgloveClient) -> list[Received]:
    """Drive forward at 0.5 m/s while receiving; stop when the last instant's pose arrived."""
    end_ns = round(SYNCS * SYNC_PERIOD_S * 1e9)
    receiving = asyncio.create_task(
        client.receive(
            lambda got: (
                any(m.log_time_ns >= end_ns for m in _of(got, "/omnid/robot1/pose"))
                and any(m.log_time_ns >= end_ns for m in _of(got, "/omnid/robot1/signals"))
            )
        )
    )
    await h.drive(0.5, SYNCS)
    return await receiving


async def test_client_sees_channels_and_the_robot_moving_as_the_truth_says() -> None:
    async with running() as h:
        client = await FoxgloveClient.connect(h.bridge.port, set(TOPICS))
        try:
            assert client.server_info["op"] == "serverInfo"
            assert client.server_info["name"] == "omnid robot1"
            for topic, (schema_name, schema_encoding) in TOPICS.items():
                channel = client.channels[topic]
                assert (channel["schemaName"], channel["schemaEncoding"]) == (
                    schema_name,
                    schema_encoding,
                ), topic
            signals_schema = json.loads(client.channels["/omnid/robot1/signals"]["schema"])
            wheel = signals_schema["properties"]["wheels"]["items"]["properties"]
            assert {"slip_mps", "force_n", "normal_force_n", "current_a", "state"} <= set(wheel)
            await client.subscribe(list(TOPICS))
            await until(
                lambda: h.bridge.channels.can.has_sinks() and h.bridge.channels.log.has_sinks()
            )
            got = await _drive_and_collect(h, client)
        finally:
            await client.close()

    poses = _of(got, "/omnid/robot1/pose")
    assert len(poses) >= SYNCS // 2  # 50 Hz over 0.4 s, one per 2 Syncs
    for m in poses:
        truth = h.truth.at(m.log_time_ns)
        position = m.content["pose"]["position"]
        assert m.content["frame_id"] == "field"
        assert position.get("x", 0.0) == truth["x_m"]
        assert position.get("y", 0.0) == truth["y_m"]
        z = m.content["pose"]["orientation"].get("z", 0.0)
        assert z == pytest.approx(math.sin(truth["heading_rad"] / 2), abs=1e-12)
    assert poses[-1].content["pose"]["position"]["x"] > 0.02  # it drove forward

    signals = _of(got, "/omnid/robot1/signals")
    assert len(signals) >= SYNCS  # 100 Hz: one per Sync
    last = signals[-1].content
    truth = h.truth.at(signals[-1].log_time_ns)
    assert last["t_s"] == pytest.approx(signals[-1].log_time_ns / 1e9, abs=1e-9)
    assert [w["slip_mps"] for w in last["wheels"]] == truth["slip_mps"]
    assert [w["force_n"] for w in last["wheels"]] == truth["force_n"]
    assert [w["state_name"] for w in last["wheels"]] == ["enabled"] * 3
    assert last["command"]["vx_mps"] == pytest.approx(0.5, abs=0.01)
    assert last["twist"]["vx_mps"] == truth["vx_mps"]

    tfs = _of(got, "/tf")
    assert tfs[-1].content["child_frame_id"] == "robot1/base"
    assert tfs[-1].content["translation"]["x"] == h.truth.at(tfs[-1].log_time_ns)["x_m"]

    scene = _of(got, "/omnid/robot1/scene")[-1].content
    entities = {e["id"]: e for e in scene["entities"]}
    assert set(entities) == {"robot1/robot", "field"}
    robot = entities["robot1/robot"]
    assert robot["frame_id"] == "robot1/base"
    assert len(robot["cubes"]) == 3  # the wheels
    assert len(robot["arrows"]) >= 4  # heading, and force arrows of the pushing wheels
    assert len(entities["field"]["lines"][0]["points"]) == 4

    frames = [m.content for m in _of(got, "/omnid/robot1/can")]
    commands = [f for f in frames if f["kind"] == "command_all"]
    assert commands and all(f["direction"] == "host->node" for f in commands)
    assert tuple(commands[-1]["fields"]["target_motor_rpm"]) == h.sent_rpm[-1]
    feedback = [f for f in frames if f["kind"] == "feedback"]
    assert {f["node"] for f in feedback} == {1, 2, 3}
    assert all(f["direction"] == "node->host" and f["dlc"] == 8 for f in feedback)

    logs = [m.content for m in _of(got, "/omnid/robot1/log")]
    assert any(m["message"].startswith("state") and m["name"] == "omnid.robot1.node1" for m in logs)


async def test_nothing_is_built_while_no_client_subscribes() -> None:
    async with running() as h:
        await h.drive(0.5, 10)
        await until(lambda: h.bridge.skipped > 0)
        assert h.bridge.channels.counts["signals"] == 0
        assert h.bridge.channels.counts["pose"] == 0


async def test_a_taken_port_is_a_start_error_naming_the_fix() -> None:
    from omnid.daemon.service import ServiceStartError

    async with running() as h:
        with pytest.raises(ServiceStartError, match="--foxglove 127.0.0.1:8766"):
            async with running(listen=f"127.0.0.1:{h.bridge.port}"):
                pass


async def test_on_a_field_the_world_scene_shows_lines_walls_goals_obstacles_and_the_ball() -> None:
    from omnid.daemon.composition import WorldSetup
    from omnid.physics.world_params import BallParams, FieldParams, KickerParams

    field = FieldParams(preset="msl", obstacles="circle 3 3 0.4; box -3 2 1 0.5 30")
    world = WorldSetup(field, BallParams(start_x_m=1.0), KickerParams())
    async with running(world=world) as h:
        client = await FoxgloveClient.connect(h.bridge.port, {"/omnid/world/scene"})
        try:
            channel = client.channels["/omnid/world/scene"]
            assert channel["schemaName"] == "foxglove.SceneUpdate"
            await client.subscribe(["/omnid/world/scene"])
            assert h.bridge.world is not None
            await until(lambda: h.bridge.world.scene.has_sinks())  # type: ignore[union-attr]
            end_ns = round(SYNCS * SYNC_PERIOD_S * 1e9)
            receiving = asyncio.create_task(
                client.receive(
                    lambda got: any(m.log_time_ns >= end_ns for m in _of(got, "/omnid/world/scene"))
                )
            )
            await h.drive(0.5, SYNCS)
            got = await receiving
        finally:
            await client.close()
    scenes = _of(got, "/omnid/world/scene")
    assert len(scenes) >= SYNCS // 2  # at the pose rate
    entities = {e["id"]: e for e in scenes[-1].content["entities"]}
    assert set(entities) == {"world/field", "world/ball", "robot1/vision"}
    seen = entities["robot1/vision"]  # the ball where the robot's vision put it, in its frame
    assert seen["frame_id"] == "robot1/base" and seen["frame_locked"] is True
    x_seen = seen["spheres"][0]["pose"]["position"]["x"]
    assert 0.7 < x_seen < 1.05  # 1 m ahead at the start, minus the robot's drive, plus noise
    drawn = entities["world/field"]
    assert len(drawn["lines"]) == 2  # the outer lines and the halfway line
    # 4 walls, 3 net pieces per goal, the box obstacle; 4 posts and the circle obstacle
    assert len(drawn["cubes"]) == 4 + 6 + 1 and len(drawn["cylinders"]) == 4 + 1
    ball = entities["world/ball"]["spheres"][0]
    assert ball["pose"]["position"]["x"] == 1.0
    assert ball["pose"]["position"]["z"] == pytest.approx(0.11)
    assert ball["size"]["x"] == pytest.approx(0.22)
