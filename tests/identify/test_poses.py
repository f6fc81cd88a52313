"""Pose logs: ROS 2 bags (rosbags' writer, sqlite3 and mcap storage), Foxglove MCAP (the mcap
package's writer), omnid record's MCAP (the Foxglove SDK); topic choice, the clock rule, and the
poses' measurement delay."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin

from omnid.cli import main
from omnid.errors import UsageError
from omnid.identify.logs import PoseLog, write_pose_csv
from omnid.identify.pose_clock import on_log_clock
from omnid.identify.pose_files import PoseOptions, read_poses, yaw
from omnid.identify.session import drive_reader, load_run
from omnid.identify.synthetic import Noise, generate_log, steps, write_candump
from omnid.nodes import FirmwareParams
from omnid.protocol import load_default_protocol
from tests.identify.logs import base_config, planted_config
from tests.identify.pose_writers import ROS_TYPES, write_bag, write_foxglove_json_mcap

T0 = 1_700_000_000.0
#: (t, x, y, heading) written; -3.0 after 0.5 is the turn by +2.78 rad (read unwrapped)
ROWS = [(T0, 1.0, 2.0, 0.5), (T0 + 0.1, 1.25, 2.5, -3.0), (T0 + 0.2, 1.5, 3.0, 3.0)]
HEADING = [0.5, 2 * math.pi - 3.0, 3.0]
TOPICS = {f"/{t.rsplit('/', 1)[-1].lower()}": t for t in ROS_TYPES}


def _check(pose: PoseLog, t_s: list[float] | None = None) -> None:
    np.testing.assert_allclose(pose.t_s, t_s or [r[0] for r in ROWS], rtol=0, atol=1e-9)
    np.testing.assert_allclose(pose.x_m, [1.0, 1.25, 1.5], atol=1e-12)
    np.testing.assert_allclose(pose.y_m, [2.0, 2.5, 3.0], atol=1e-12)
    np.testing.assert_allclose(pose.heading_rad, HEADING, atol=1e-12)


@pytest.mark.parametrize(
    ("q", "expected"),
    [
        ((0.0, 0.0, 0.0, 1.0), 0.0),
        ((0.0, 0.0, 0.7071067811865476, 0.7071067811865476), math.pi / 2),
        ((0.0, 0.0, -0.3826834323650898, 0.9238795325112867), -math.pi / 4),
        ((0.0, 0.0, 1.0, 0.0), math.pi),
        ((0.0, 0.0, 2.0, 2.0), math.pi / 2),  # not normalised: the same rotation
        # yaw 0.5 after a roll of 0.2 (ZYX): the roll does not change the yaw
        ((0.09672983749092606, 0.024699182544331684, 0.2461679699645253, 0.9640718953917106), 0.5),
    ],
)
def test_heading_is_the_yaw_of_the_quaternion(q: tuple[float, ...], expected: float) -> None:
    assert yaw(*q) == pytest.approx(expected, abs=1e-6)


@pytest.fixture(scope="module", params=[StoragePlugin.SQLITE3, StoragePlugin.MCAP])
def bag(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A bag with every ROS 2 type, received 50 ms after the stamps."""
    path = tmp_path_factory.mktemp("bag") / "rosbag2_run"
    return write_bag(path, TOPICS, ROWS, request.param, receive_delay_s=0.05)


@pytest.mark.parametrize("topic", sorted(TOPICS))
def test_every_ros2_type_of_a_bag_is_read_on_its_header_stamps(bag: Path, topic: str) -> None:
    frame = "base_link" if TOPICS[topic] == "tf2_msgs/msg/TFMessage" else None
    pose = read_poses(bag, PoseOptions(topic, frame))
    _check(pose)  # the stamps, not the receive times 50 ms later
    assert TOPICS[topic] in pose.source and "message stamps" in pose.source


def test_the_storage_file_of_an_mcap_bag_reads_alone(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "b", TOPICS, ROWS, StoragePlugin.MCAP)
    (storage,) = bag.glob("*.mcap")  # the mcap package and rosbags' typestore, no metadata.yaml
    for topic, msgtype in TOPICS.items():
        frame = "base_link" if msgtype == "tf2_msgs/msg/TFMessage" else None
        _check(read_poses(storage, PoseOptions(topic, frame)))


def test_a_bag_with_several_pose_topics_names_them(bag: Path) -> None:
    with pytest.raises(UsageError, match="--pose-topic") as info:
        read_poses(bag)
    for topic in ("/posestamped", "/posewithcovariancestamped", "/odometry"):
        assert f"{topic} ({TOPICS[topic]})" in str(info.value)
    with pytest.raises(UsageError, match=r"no topic '/nope'.*/odometry \(nav_msgs/msg/Odometry\)"):
        read_poses(bag, PoseOptions("/nope"))


def test_a_transform_topic_needs_its_child_frame(bag: Path) -> None:
    with pytest.raises(UsageError, match=r"several frames \(base_link, marker\).*--pose-frame"):
        read_poses(bag, PoseOptions("/tfmessage"))
    with pytest.raises(UsageError, match="no transform of child frame 'wheel'"):
        read_poses(bag, PoseOptions("/tfmessage", "wheel"))
    marker = read_poses(bag, PoseOptions("/tfmessage", "marker"))
    np.testing.assert_allclose(marker.x_m, [6.0, 6.25, 6.5])
    np.testing.assert_allclose(marker.heading_rad, [1.0, 1.0, 1.0])


def test_the_only_pose_topic_is_chosen_and_a_folder_without_metadata_refused(
    tmp_path: Path,
) -> None:
    bag = write_bag(tmp_path / "one", {"/mocap/pose": "geometry_msgs/msg/PoseStamped"}, ROWS)
    _check(read_poses(bag))
    (tmp_path / "empty").mkdir()
    with pytest.raises(UsageError, match="metadata.yaml"):
        read_poses(tmp_path / "empty")


def test_a_foxglove_pose_in_frame_json_topic_of_an_mcap_file(tmp_path: Path) -> None:
    path = write_foxglove_json_mcap(tmp_path / "loc.mcap", ROWS)
    pose = read_poses(path)  # /battery beside it is no pose topic
    _check(pose)
    assert "foxglove.PoseInFrame" in pose.source
    with pytest.raises(UsageError, match=r"/battery has type example.Battery, not a pose type"):
        read_poses(path, PoseOptions("/battery"))
    two = write_foxglove_json_mcap(tmp_path / "two.mcap", ROWS, ("/a/pose", "/b/pose"))
    with pytest.raises(
        UsageError,
        match=r"several pose topics.*/a/pose \(foxglove.PoseInFrame\), /b/pose",
    ):
        read_poses(two)
    _check(read_poses(two, PoseOptions("/b/pose")))
    many = read_poses(write_foxglove_json_mcap(tmp_path / "m.mcap", ROWS, several=True))
    _check(many)  # the first pose of each PosesInFrame
    assert any("several poses; the first is used" in w for w in many.warnings)


def test_an_mcap_file_without_a_pose_topic_lists_its_topics(tmp_path: Path) -> None:
    path = write_foxglove_json_mcap(tmp_path / "x.mcap", ROWS, topics=())
    with pytest.raises(UsageError, match=r"no pose topic.*/battery \(example.Battery\)"):
        read_poses(path)


def test_the_pose_topics_of_an_omnid_record_mcap(tmp_path: Path) -> None:
    from omnid.foxglove.mcap_file import McapRecording
    from omnid.foxglove.scene import RobotShape

    path = tmp_path / "rec.mcap"
    shape = RobotShape((0.0, 2.1, 4.2), 0.2, 0.05)
    sim_t = [1.0, 1.1, 1.2]  # the simulation time axis, as omnid record's CAN frames
    with McapRecording(path, "robot1", shape, ((-5.0, -5.0), (5.0, 5.0))) as rec:
        for t, (_t, x, y, h) in zip(sim_t, ROWS, strict=True):
            record = {"t_s": t, "pose": {"x_m": x, "y_m": y, "heading_rad": h}}
            rec.state(record | {"twist": {}, "wheels": []})
    pose = read_poses(path)  # /omnid/robot1/pose, foxglove.PoseInFrame in protobuf
    _check(pose, sim_t)
    assert "/omnid/robot1/pose (foxglove.PoseInFrame)" in pose.source
    _check(read_poses(path, PoseOptions("/omnid/robot1/signals")), sim_t)  # omnid.Signals JSON
    _check(read_poses(path, PoseOptions("/tf")), sim_t)  # foxglove.FrameTransform, robot1/base


def test_poses_outside_the_can_log_are_dropped_and_disjoint_ones_refused() -> None:
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    pose = PoseLog(t, t + 10.0, t + 20.0, t * 0.0)
    inside = on_log_clock(pose, 1.5, 3.5, name="p.csv")
    np.testing.assert_array_equal(inside.t_s, [2.0, 3.0])
    np.testing.assert_array_equal(inside.x_m, [12.0, 13.0])
    assert inside.warnings == (
        "p.csv: 2 poses before and 1 after the CAN log's span dropped "
        "(poses 0.000 .. 4.000 s, CAN log 1.500 .. 3.500 s)",
    )
    shifted = on_log_clock(pose, T0, T0 + 10.0, offset_s=T0)
    np.testing.assert_array_equal(shifted.t_s - T0, t)
    assert shifted.warnings == ()
    with pytest.raises(UsageError, match=r"do not overlap.*--pose-offset 1700000000\.000000"):
        on_log_clock(pose, T0, T0 + 10.0, name="p.csv")


# --- the measurement delay of the poses, planted in a synthetic log


@pytest.fixture(scope="module")
def generated():
    """A log of the planted robot (the preset's model is not the robot, as on a real floor)."""
    cfg = base_config()
    noise = Noise(pose_m=0.002)
    gen = generate_log(
        planted_config().robot_params(),
        steps(3.0, seed=5),
        load_default_protocol(),
        cfg.build(FirmwareParams),
        noise,
    )
    return cfg, gen


def _late(pose: PoseLog, latency_s: float) -> PoseLog:
    """The poses as a localisation ``latency_s`` late stamps them."""
    return PoseLog(pose.t_s + latency_s, pose.x_m, pose.y_m, pose.heading_rad)


@pytest.mark.parametrize("latency_s", [0.0, 0.05, 0.12, -0.03])
def test_a_planted_pose_latency_is_estimated_within_a_pose_period(
    tmp_path: Path, generated, latency_s: float
) -> None:
    cfg, gen = generated
    log, poses = tmp_path / "run.log", tmp_path / "poses.csv"
    write_candump(log, gen.messages)
    write_pose_csv(poses, _late(gen.pose, latency_s))
    run = load_run(log, poses, cfg, drive_reader(cfg))
    estimate = run.signals.estimate_pose_delay(run.trace([cfg.robot_params()]))
    assert estimate == pytest.approx(latency_s, abs=0.015)  # the poses' period: 10 ms
    if latency_s > 0:  # the last poses fall after the CAN log's end
        assert any("after the CAN log's span dropped" in w for w in run.pose_warnings)


def test_the_command_line_fits_with_the_poses_of_a_ros2_bag(tmp_path: Path, generated) -> None:
    cfg, gen = generated
    log = tmp_path / "run.log"
    write_candump(log, gen.messages)
    late = _late(gen.pose, 0.04)  # a motion capture stamping 40 ms late, received 5 ms later
    rows = list(zip(late.t_s, late.x_m, late.y_m, late.heading_rad, strict=True))
    bag = write_bag(
        tmp_path / "mocap_bag",
        {"/mocap/pose": "geometry_msgs/msg/PoseStamped"},
        rows,
        StoragePlugin.MCAP,
        receive_delay_s=0.005,
    )
    out = tmp_path / "fit"
    args = ["identify", str(log), "--poses", str(bag), "--fit", "robot.mass_kg"]
    args += ["--samples", "1", "--starts", "1", "--max-evaluations", "3", "--out", str(out)]
    assert main(args) == 0
    report = (out / "report.md").read_text()
    line = next(s for s in report.splitlines() if s.startswith("- Poses of run.log"))
    assert "/mocap/pose (geometry_msgs/msg/PoseStamped), message stamps" in line
    delay_ms = float(re.search(r"measurement delay ([-\d.]+) ms", line).group(1))  # type: ignore[union-attr]
    assert delay_ms == pytest.approx(40.0, abs=15.0)
    assert "| `robot.mass_kg` |" in report


def test_the_command_line_refuses_disjoint_poses_and_a_missing_bag(
    tmp_path: Path, generated, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg, gen = generated
    log = tmp_path / "run.log"
    write_candump(log, gen.messages)
    rows = [(t - T0, x, y, h) for t, x, y, h in ROWS]  # seconds from the start, not UNIX times
    bag = write_bag(tmp_path / "b", {"/p": "geometry_msgs/msg/PoseStamped"}, rows)
    assert main(["identify", str(log), "--poses", str(bag), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "do not overlap" in err and "--pose-offset 1700000000" in err
    assert main(["identify", str(log), "--poses", str(tmp_path / "nope"), "--out", "o"]) == 2
    assert "no such file or folder" in capsys.readouterr().err
