"""The bulk encoder of simulate's trace.mcap against the SDK's messages, one by one."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader

from omnid.foxglove.channels import robot_shape
from omnid.foxglove.mcap_file import McapRecording
from omnid.foxglove.offline import trace_record, write_trace_messages
from omnid.foxglove.scene import RobotShape, pose_message, scene_message, transform_message
from omnid.foxglove.signals import Decimator, log_time_ns
from omnid.foxglove.trace_encode import (
    ROW_COLUMNS,
    due_rows,
    log_times_ns,
    pose_messages,
    signals_messages,
)
from omnid.offline.metrics import BodyCommand
from omnid.offline.run import plan_sampling, run_batch
from omnid.physics import RobotParams
from omnid.trace import TRACE_COLUMNS

SHAPE = RobotShape((math.pi / 3, math.pi, 5 * math.pi / 3), 0.2, 0.05)
FIELD = ((-6.0, -4.0), (6.0, 4.0))


def _rows(n: int, seed: int) -> np.ndarray:
    """Rows of every kind of value: zeros (left out), -0.0, tiny, large, non-finite."""
    rng = np.random.default_rng(seed)
    rows = rng.normal(size=(n, len(ROW_COLUMNS))) * rng.choice([0.0, 1e-5, 1.0, 300.0], (n, 9))
    rows[1::7, 0] = -0.0
    rows[2::11, 1] = np.nan
    rows[3::13, 3] = np.inf
    rows[4::17, 6] = -np.inf
    rows[5::19, 4] = 0.2e-2  # an arrow of 2e-5 m: below the 1e-4 m that draws one
    return rows


def test_pose_transform_and_scene_are_the_sdk_encoding_byte_for_byte() -> None:
    n = 600
    rows = _rows(n, seed=3)
    t_s = np.concatenate([[0.0, 0.5, 1.0, 127.99, 128.0, 16384.02], np.linspace(0, 900, n - 6)])
    ns = log_times_ns(t_s)
    shape = (SHAPE.angles_rad, SHAPE.distance_m, SHAPE.wheel_radius_m)
    poses, transforms, scenes = pose_messages(ns, rows, "robot7", shape, FIELD)
    for k in range(n):
        r = rows[k].tolist()
        record = {
            "t_s": float(t_s[k]),
            "pose": {"x_m": r[0], "y_m": r[1], "heading_rad": r[2]},
            "wheels": [{"force_n": r[3 + j], "slip_mps": r[6 + j]} for j in range(3)],
        }
        assert ns[k] == log_time_ns(float(t_s[k]))
        assert poses[k] == pose_message(record).encode(), k
        assert transforms[k] == transform_message(record, "robot7").encode(), k
        assert scenes[k] == scene_message(record, "robot7", SHAPE, FIELD).encode(), k


def test_due_rows_are_the_decimators() -> None:
    rng = np.random.default_rng(5)
    t = np.cumsum(rng.choice([0.001, 0.0015, 0.004, 0.1], size=3000))  # gaps included
    for rate_hz in (50.0, 100.0, 333.0):
        decimator = Decimator(rate_hz, float(t[0]))
        expected = [k for k, value in enumerate(t.tolist()) if decimator.due(value)]
        assert due_rows(t, rate_hz).tolist() == expected


def test_signal_messages_are_the_records_at_nine_digits() -> None:
    rng = np.random.default_rng(9)
    columns = {name: rng.normal(size=40) * 10.0 ** rng.integers(-6, 6) for name in TRACE_COLUMNS}
    columns["current2_a"][3] = np.nan
    columns["x_m"][4] = -np.inf
    command = {"vx_mps": 1.5, "vy_mps": 0.0, "omega_radps": -0.25}
    rows = np.array([0, 3, 4, 39])
    for k, text in zip(rows.tolist(), signals_messages(columns, rows, command), strict=True):
        got = json.loads(text)
        want = trace_record(columns, k, convert=lambda v: float(format(v, ".9g")))
        assert got["command"] == command
        assert got["pose"]["x_m"] == (None if k == 4 else want["pose"]["x_m"])
        assert got["twist"] == want["twist"] and got["t_s"] == want["t_s"]
        if k == 3:
            assert got["wheels"][1].pop("current_a") is None
            want["wheels"][1].pop("current_a")
        assert got["wheels"] == want["wheels"]


def _messages(path: Path) -> dict[str, list[tuple[int, str, bytes]]]:
    """[(log time, schema name, payload)] per topic, in file order, and the channel list."""
    out: dict[str, list[tuple[int, str, bytes]]] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        for channel in summary.channels.values():
            out.setdefault(channel.topic, [])
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            assert schema is not None
            out[channel.topic].append((message.log_time, schema.name, message.data))
    return out


def _trace(seconds: float) -> dict[str, Any]:
    params = RobotParams()
    blocks: list[np.ndarray] = []
    sampling = plan_sampling(params.controller.rate_hz, seconds, 0.001)
    run_batch([params], BodyCommand(1.5, 0.5, 1.0), sampling, lambda b: blocks.append(b[:, 0]))
    table = np.concatenate(blocks)
    return {name: table[:, k] for k, name in enumerate(TRACE_COLUMNS)}


def test_a_bulk_trace_mcap_holds_the_row_by_row_recordings_messages(tmp_path: Path) -> None:
    data = _trace(0.6)
    command = {"vx_mps": 1.5, "vy_mps": 0.5, "omega_radps": 1.0}
    shape = robot_shape(RobotParams())
    with McapRecording(tmp_path / "rows.mcap", "robot1", shape, FIELD) as rec:
        for k in range(len(data["t_s"])):
            rec.state(trace_record(data, k), command)
    with McapRecording(tmp_path / "bulk.mcap", "robot1", shape, FIELD) as rec:
        write_trace_messages(rec, data, command)
    rows, bulk = _messages(tmp_path / "rows.mcap"), _messages(tmp_path / "bulk.mcap")
    assert sorted(rows) == sorted(bulk)  # the same channels
    assert [len(rows[t]) for t in sorted(rows)] == [len(bulk[t]) for t in sorted(rows)]
    assert len(bulk["/omnid/robot1/pose"]) == 31 and len(bulk["/omnid/robot1/signals"]) == 61
    for topic in ("/omnid/robot1/pose", "/tf", "/omnid/robot1/scene"):
        assert bulk[topic] == rows[topic], topic  # times, schema and protobuf bytes
    for (t_a, schema_a, a), (t_b, schema_b, b) in zip(
        rows["/omnid/robot1/signals"], bulk["/omnid/robot1/signals"], strict=True
    ):
        assert (t_a, schema_a) == (t_b, schema_b)
        assert json.loads(b) == _nine_digits(json.loads(a))


def _nine_digits(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: v if k == "command" else _nine_digits(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_nine_digits(v) for v in value]
    return float(format(value, ".9g")) if isinstance(value, float) else value


@pytest.mark.parametrize("n", [0, 1])
def test_short_traces(n: int, tmp_path: Path) -> None:
    data = {name: np.zeros(n) for name in TRACE_COLUMNS}
    with McapRecording(tmp_path / "t.mcap", "robot1", robot_shape(RobotParams()), FIELD) as rec:
        write_trace_messages(rec, data, {"vx_mps": 0.0, "vy_mps": 0.0, "omega_radps": 0.0})
    assert len(_messages(tmp_path / "t.mcap").get("/omnid/robot1/scene", [])) == n
