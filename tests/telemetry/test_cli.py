"""The client commands against a running daemon: query, control, record, monitor."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path

import pytest

from omnid.cli import main
from omnid.trace import TRACE_COLUMNS, read_trace
from tests.telemetry.telemetry_harness import Harness, running, telemetry_service


def _cli(endpoint: str, *args: str) -> list[str]:
    return [*args, "--zenoh-connect", endpoint, "--preset", "none"]


async def _run_while_driving(h: Harness, argv: list[str]) -> int:
    """Run a blocking command in a thread while the lockstep daemon keeps advancing."""
    task = asyncio.create_task(asyncio.to_thread(main, argv))
    while not task.done():
        h.command((50.0, 50.0, 50.0))
        await h.syncs(2)
        await asyncio.sleep(0.005)
    return await task


async def test_query_prints_one_json_object_per_reply(endpoint: str, capsys) -> None:
    async with running(telemetry_service(endpoint)) as h:
        assert await _run_while_driving(h, _cli(endpoint, "query", "state")) == 0
        lines = capsys.readouterr().out.splitlines()
        assert len(lines) == 1
        reply = json.loads(lines[0])
        assert reply["key"] == "omnid/robot1/state"
        assert set(reply["value"]) == {"t_s", "pose", "twist", "wheels"}
        assert await asyncio.to_thread(main, _cli(endpoint, "query", "omnid/robot1/**")) == 0
        keys = [json.loads(line)["key"] for line in capsys.readouterr().out.splitlines()]
        assert "omnid/robot1/info" in keys and "omnid/robot1/state" in keys


async def test_control_exit_codes(endpoint: str, capsys) -> None:
    async with running(telemetry_service(endpoint)) as h:
        argv = _cli(endpoint, "control", "pose", "x_m=2.0")
        assert await asyncio.to_thread(main, argv) == 1
        assert capsys.readouterr().err == (
            "omnid control: error: control is disabled: start omnid run with --allow-control "
            "(or telemetry.allow_control = true)\n"
        )
        assert float(h.daemon.robots.x_m[0]) == 0.0
    async with running(telemetry_service(endpoint, allow_control=True)) as h:
        assert await asyncio.to_thread(main, argv) == 0
        assert json.loads(capsys.readouterr().out)["change"]["x_m"] == 2.0
        assert float(h.daemon.robots.x_m[0]) == 2.0
        argv = _cli(endpoint, "control", "fault", "kind=encoder_stuck", "wheel=9")
        assert await asyncio.to_thread(main, argv) == 1
        err = capsys.readouterr().err
        assert err.startswith("omnid control: error: control.fault.wheel = 9")
        assert "{" not in err
    assert main(_cli(endpoint, "control", "pose", "x_m")) == 2


def test_query_without_daemon_exits_1(endpoint: str, capsys) -> None:
    assert main(_cli(endpoint, "query", "state", "--timeout", "0.3")) == 1
    assert "no reply" in capsys.readouterr().err


async def test_record_writes_a_simulate_trace(endpoint: str, tmp_path: Path) -> None:
    out = tmp_path / "live.csv"
    async with running(telemetry_service(endpoint)) as h:
        argv = _cli(endpoint, "record", str(out), "--count", "20", "--duration", "20")
        assert await _run_while_driving(h, argv) == 0
    data = read_trace(out)
    assert list(data) == list(TRACE_COLUMNS)
    assert len(data["t_s"]) == 20
    assert all(b > a for a, b in zip(data["t_s"], data["t_s"][1:], strict=False))
    assert data["motor1_radps"][-1] > 0.0  # the commanded +50 rad/s shows in the trace


@pytest.mark.parametrize("encoding", ["json", "binary"])
async def test_monitor_once_shows_the_wheel_table(endpoint: str, capsys, encoding: str) -> None:
    async with running(telemetry_service(endpoint, encoding=encoding)) as h:
        argv = _cli(endpoint, "monitor", "--once", "--timeout", "10")
        assert await _run_while_driving(h, argv) == 0
    screen = capsys.readouterr().out
    assert "daemon alive" in screen
    assert "slip m/s" in screen and "flags" in screen
    rows = [line.split() for line in screen.splitlines() if line.strip()[:1] in "123"]
    assert [r[0] for r in rows[-3:]] == ["1", "2", "3"]
    assert all(r[8] == "enabled" for r in rows[-3:])


async def test_monitor_plotjuggler_sends_flat_json_datagrams(endpoint: str) -> None:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as udp:
        udp.bind(("127.0.0.1", 0))
        udp.settimeout(0.01)
        port = udp.getsockname()[1]
        async with running(telemetry_service(endpoint)) as h:
            argv = _cli(
                endpoint, "monitor", "--plotjuggler", f"127.0.0.1:{port}", "--duration", "2"
            )
            assert await _run_while_driving(h, argv) == 0
        datagrams = []
        while True:
            try:
                datagrams.append(json.loads(udp.recv(65536)))
            except TimeoutError:
                break
    assert len(datagrams) > 5
    last = datagrams[-1]
    assert set(TRACE_COLUMNS) <= set(last)
    assert last["state1"] == 2  # enabled
    assert last["t_s"] > datagrams[0]["t_s"]


def test_run_with_taken_telemetry_port_exits_1_naming_the_fix(endpoint: str, capsys) -> None:
    """A second daemon on the same zenoh port: a one-paragraph error and exit 1, no traceback."""
    import socket

    port = int(endpoint.rsplit(":", 1)[1])
    with socket.socket() as holder:
        holder.bind(("127.0.0.1", port))
        holder.listen()
        argv = [
            "run",
            "--interface",
            "virtual",
            "--channel",
            f"taken-port-{port}",
            "--zenoh-listen",
            endpoint,
        ]
        assert main(argv) == 1
    err = capsys.readouterr().err
    assert f"cannot open zenoh session (listen {endpoint})" in err
    assert "--zenoh-listen" in err and "--no-telemetry" in err
    assert "Traceback" not in err and ".rs:" not in err
