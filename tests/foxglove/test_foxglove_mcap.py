"""MCAP files read back with the mcap package: simulate's trace.mcap, omnid record --format mcap
from a running daemon, and what a killed recorder leaves (and --recover)."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader

from omnid.cli import main
from omnid.foxglove.mcap_file import McapDamaged, read_summary, recovered_path
from omnid.telemetry.params import TelemetryParams
from omnid.telemetry.service import TelemetryService
from omnid.telemetry.session import SessionSpec
from omnid.testing.child import free_port
from omnid.trace import read_trace
from tests.foxglove.foxglove_harness import Harness, running
from tests.foxglove.foxglove_ws import protobuf_decoder


def _read(path: Path) -> tuple[dict[str, str], dict[str, list[tuple[int, Any]]]]:
    """(schema name per topic, [(log_time, decoded content)] per topic) of a complete file."""
    schemas: dict[str, str] = {}
    messages: dict[str, list[tuple[int, Any]]] = {}
    decoders: dict[int, Any] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            assert schema is not None
            schemas[channel.topic] = schema.name
            if schema.id not in decoders:
                decoders[schema.id] = (
                    protobuf_decoder(schema.name, schema.data)
                    if schema.encoding == "protobuf"
                    else json.loads
                )
            content = decoders[schema.id](message.data)
            messages.setdefault(channel.topic, []).append((message.log_time, content))
        assert summary.statistics.message_count == sum(len(m) for m in messages.values())
    return schemas, messages


def test_simulate_writes_a_trace_mcap_matching_its_csv(tmp_path: Path) -> None:
    argv = ["simulate", "--duration", "1", "--out", str(tmp_path), "--no-figure"]
    assert main([*argv, "--preset", "paper"]) == 0
    schemas, messages = _read(tmp_path / "trace.mcap")
    assert schemas == {
        "/omnid/robot1/pose": "foxglove.PoseInFrame",
        "/tf": "foxglove.FrameTransform",
        "/omnid/robot1/scene": "foxglove.SceneUpdate",
        "/omnid/robot1/signals": "omnid.Signals",
    }
    # 1 s from t = 0: pose, transform and scene at 50 Hz, signals at 100 Hz, both ends included
    assert [len(messages[t]) for t in schemas] == [51, 51, 51, 101]
    signal_times = [t for t, _ in messages["/omnid/robot1/signals"]]
    assert signal_times == [k * 10_000_000 for k in range(101)]
    pose_times = [t for t, _ in messages["/omnid/robot1/pose"]]
    assert pose_times == [k * 20_000_000 for k in range(51)]
    csv = read_trace(tmp_path / "trace.csv")
    k = 500  # t = 0.5 s, row 500 of the 1 ms trace
    log_time, sig = messages["/omnid/robot1/signals"][50]
    assert log_time == 500_000_000 and sig["t_s"] == pytest.approx(csv["t_s"][k])
    assert sig["pose"]["x_m"] == pytest.approx(csv["x_m"][k], rel=1e-8)
    assert sig["wheels"][1]["slip_mps"] == pytest.approx(csv["slip2_mps"][k], rel=1e-8)
    assert sig["command"] == {"vx_mps": 2.0, "vy_mps": 0.0, "omega_radps": 0.0}
    _, pose = messages["/omnid/robot1/pose"][25]
    assert pose["pose"]["position"]["x"] == pytest.approx(csv["x_m"][k], rel=1e-8)


def _telemetry(endpoint: str) -> TelemetryService:
    from omnid.physics import RobotParams

    params = TelemetryParams(listen=endpoint)
    return TelemetryService(params, SessionSpec(listen=(endpoint,)), RobotParams())


async def _drive_while(h: Harness, busy: Any) -> None:
    """Keep the lockstep daemon advancing at 0.5 m/s while ``busy()`` is true."""
    while busy():
        await h.drive(0.5, 5)
        await asyncio.sleep(0.005)


async def test_record_mcap_from_a_running_daemon(tmp_path: Path) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    out = tmp_path / "live.mcap"
    async with running([_telemetry(endpoint)]) as h:
        argv = ["record", "--format", "mcap", str(out), "--count", "40", "--duration", "30"]
        task = asyncio.create_task(
            asyncio.to_thread(main, [*argv, "--zenoh-connect", endpoint, "--preset", "none"])
        )
        await _drive_while(h, lambda: not task.done())
        assert await task == 0
    schemas, messages = _read(out)
    assert schemas["/omnid/robot1/signals"] == "omnid.Signals"
    assert schemas["/omnid/robot1/scene"] == "foxglove.SceneUpdate"
    signals = messages["/omnid/robot1/signals"]
    # 40 state records at 100 Hz: 40 signals, every second one a pose (50 Hz)
    assert len(signals) == 40
    assert len(messages["/omnid/robot1/pose"]) == 20 == len(messages["/tf"])
    times = [t for t, _ in signals]
    assert all(b - a == 10_000_000 for a, b in zip(times, times[1:], strict=False))
    assert all(t == round(s["t_s"] * 1e9) for t, s in signals)
    assert signals[-1][1]["wheels"][0]["state_name"] == "enabled"
    assert signals[-1][1]["pose"]["x_m"] > signals[0][1]["pose"]["x_m"]  # it drove forward


async def test_record_mcap_with_can_frames_puts_bus_and_truth_on_one_time_axis(
    tmp_path: Path,
) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    out = tmp_path / "bus.mcap"
    async with running([_telemetry(endpoint)]) as h:
        argv = ["record", str(out), "--count", "30", "--duration", "30", "--can-frames"]
        argv += ["--set", 'bus.interface="virtual"', "--set", f'bus.channel="{h.channel}"']
        task = asyncio.create_task(
            asyncio.to_thread(main, [*argv, "--zenoh-connect", endpoint, "--preset", "none"])
        )
        await _drive_while(h, lambda: not task.done())
        assert await task == 0
    schemas, messages = _read(out)
    assert schemas["/omnid/robot1/can"] == "omnid.CanFrame"
    frames = messages["/omnid/robot1/can"]
    kinds = {f["kind"] for _, f in frames}
    assert {"command_all", "sync", "feedback", "status"} <= kinds
    signal_times = [t for t, _ in messages["/omnid/robot1/signals"]]
    # the frames fall inside the recorded span, each within one record period of a record
    inside = [t for t, _ in frames if signal_times[0] <= t <= signal_times[-1]]
    assert len(inside) >= len(frames) // 2
    assert all(t == round(f["t_s"] * 1e9) for t, f in frames)


def _start_recorder(endpoint: str, out: Path) -> subprocess.Popen[bytes]:
    argv = ["record", str(out), "--zenoh-connect", endpoint, "--preset", "none"]
    return subprocess.Popen(
        [sys.executable, "-m", "omnid", *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )


async def _record_then(sig: int, tmp_path: Path) -> tuple[Path, subprocess.Popen[bytes]]:
    """Run a recorder process until it has flushed data, then send it ``sig``."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    out = tmp_path / "run.mcap"
    async with running([_telemetry(endpoint)]) as h:
        proc = _start_recorder(endpoint, out)
        deadline = time.monotonic() + 30
        created: list[float] = []

        def recording() -> bool:
            """Until the file is 2.5 s old: the recorder (flushing every second) has flushed."""
            if not created and out.exists():
                created.append(time.monotonic())
            old = bool(created) and time.monotonic() - created[0] > 2.5
            return not old and time.monotonic() < deadline and proc.poll() is None

        await _drive_while(h, recording)
        os.kill(proc.pid, sig)
        proc.communicate(timeout=10)
    return out, proc


async def test_a_killed_recorder_leaves_a_file_recover_makes_readable(tmp_path: Path) -> None:
    out, proc = await _record_then(signal.SIGKILL, tmp_path)
    assert proc.returncode == -signal.SIGKILL
    with pytest.raises(McapDamaged, match=r"omnid record --recover .*run\.mcap"):
        read_summary(out)
    assert main(["record", "--recover", str(out)]) == 0
    _, messages = _read(recovered_path(out))
    signals = messages["/omnid/robot1/signals"]
    assert len(signals) >= 20  # at least one flushed chunk
    times = [t for t, _ in signals]
    assert times == sorted(times) and len(set(times)) == len(times)


async def test_sigterm_closes_the_recording_cleanly(tmp_path: Path) -> None:
    out, proc = await _record_then(signal.SIGTERM, tmp_path)
    assert proc.returncode == 0
    counts = read_summary(out)
    assert counts["/omnid/robot1/signals"] >= 20
    assert counts["/omnid/robot1/pose"] == pytest.approx(counts["/omnid/robot1/signals"] / 2, abs=1)


async def test_record_mcap_on_a_field_writes_the_world_scene_with_the_ball(tmp_path: Path) -> None:
    from omnid.daemon.composition import WorldSetup
    from omnid.physics.world_params import BallParams, FieldParams, KickerParams

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    out = tmp_path / "world.mcap"
    world = WorldSetup(FieldParams(preset="msl"), BallParams(start_x_m=3.0), KickerParams())
    async with running([_telemetry(endpoint)], world=world) as h:
        argv = ["record", str(out), "--count", "40", "--duration", "30", "--preset", "none"]
        argv += ["--set", 'field.preset="msl"', "--zenoh-connect", endpoint]
        task = asyncio.create_task(asyncio.to_thread(main, argv))
        await _drive_while(h, lambda: not task.done())
        assert await task == 0
    schemas, messages = _read(out)
    assert schemas["/omnid/world/scene"] == "foxglove.SceneUpdate"
    scenes = messages["/omnid/world/scene"]
    assert len(scenes) >= 10  # the world record at the state rate, kept at the pose rate
    entities = {e["id"]: e for e in scenes[-1][1]["entities"]}
    assert entities["world/ball"]["spheres"][0]["pose"]["position"]["x"] == 3.0
    assert len(entities["world/field"]["cylinders"]) == 4  # the posts


async def test_record_csv_on_a_field_writes_the_ball_and_the_world_events(tmp_path: Path) -> None:
    """The trace CSV, FILE.ball.csv (simulate's ball.csv columns) and FILE.events.csv (the
    world's events only): the robot drives into the ball 4 cm ahead of its footprint."""
    import csv

    from omnid.daemon.composition import WorldSetup
    from omnid.physics.world_params import BallParams, FieldParams, KickerParams

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    out = tmp_path / "run.csv"
    ball_x = 0.25 + 0.11 + 0.04  # footprint radius + ball radius + the gap
    world = WorldSetup(FieldParams(preset="msl"), BallParams(start_x_m=ball_x), KickerParams())
    async with running([_telemetry(endpoint)], world=world) as h:
        argv = ["record", str(out), "--count", "60", "--duration", "30", "--preset", "none"]
        task = asyncio.create_task(asyncio.to_thread(main, [*argv, "--zenoh-connect", endpoint]))
        await _drive_while(h, lambda: not task.done())
        assert await task == 0
    assert len(read_trace(out)["t_s"]) == 60
    with (tmp_path / "run.ball.csv").open(encoding="utf-8") as f:
        balls = list(csv.DictReader(f))
    assert list(balls[0]) == ["t_s", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "in_goal"]
    assert float(balls[0]["x_m"]) == pytest.approx(ball_x)
    assert float(balls[0]["z_m"]) == pytest.approx(0.11, abs=1e-3)  # resting: its radius
    assert float(balls[-1]["x_m"]) > ball_x + 0.05  # pushed along +x
    times = [float(b["t_s"]) for b in balls]
    assert times == sorted(times)
    with (tmp_path / "run.events.csv").open(encoding="utf-8") as f:
        events = list(csv.DictReader(f))
    assert list(events[0]) == ["t_s", "kind", "a", "b", "value"]
    touch = [e for e in events if e["kind"] == "contact" and {e["a"], e["b"]} == {"robot1", "ball"}]
    assert touch and float(touch[0]["value"]) > 0.1  # the approach speed, m/s
    assert {e["kind"] for e in events} <= {"contact", "goal", "kick"}
