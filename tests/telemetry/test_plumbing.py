"""Event records, the drop-oldest publisher queue, and zenoh config from files and flags."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest

from omnid.daemon.events import DaemonEvent
from omnid.nodes.event_log import FirmwareEvent
from omnid.telemetry.events import event_record
from omnid.telemetry.params import TelemetryParams
from omnid.telemetry.publisher import QueuedPublisher
from omnid.telemetry.session import (
    SessionSpec,
    TelemetryConfigError,
    client_spec,
    daemon_spec,
    zenoh_config,
)


def test_event_records() -> None:
    rec = event_record(FirmwareEvent(0.25, 2, "state", "DISABLED -> ENABLED"), 9.0)
    assert rec == {
        "t_s": 0.25,
        "kind": "state",
        "node": 2,
        "detail": "DISABLED -> ENABLED",
        "source": "node",
    }
    rec = event_record(DaemonEvent(1.0, "bus_down", {"reason": "ENETDOWN"}), 9.0)
    assert rec == {"t_s": 1.0, "kind": "bus_down", "reason": "ENETDOWN", "source": "daemon"}
    assert event_record(object(), 3.0)["t_s"] == 3.0


def test_queue_drops_oldest_and_counts() -> None:
    gate = threading.Event()
    sent: list[int] = []

    def send(item: int) -> None:
        gate.wait(5)
        sent.append(item)

    pub = QueuedPublisher(send, maxlen=3, name="omnid-zenoh-test")
    pub.offer(0)  # taken by the thread, which then blocks in send
    for _ in range(100):
        if not pub._queue:
            break
        threading.Event().wait(0.01)
    for i in range(1, 8):
        pub.offer(i)  # 1..7 into a queue of 3: 1..4 dropped
    gate.set()
    pub.close()
    assert sent == [0, 5, 6, 7]
    assert pub.dropped == 4 and pub.sent == 4


def test_send_errors_do_not_kill_the_thread() -> None:
    def send(item: int) -> None:
        if item == 1:
            raise RuntimeError("boom")

    pub = QueuedPublisher(send, maxlen=8, name="omnid-zenoh-test")
    for i in range(3):
        pub.offer(i)
    pub.close()
    assert pub.failed == 1 and pub.sent == 2


def test_specs_from_params() -> None:
    p = TelemetryParams()
    assert daemon_spec(p).listen == ("tcp/127.0.0.1:7448",)
    assert client_spec(p).connect == ("tcp/127.0.0.1:7448",) and client_spec(p).listen == ()
    assert client_spec(p, connect="tcp/10.0.0.5:7448").connect == ("tcp/10.0.0.5:7448",)
    assert daemon_spec(p, listen="").listen == ()
    # a zenoh config file brings its own endpoints; only flags replace them
    assert daemon_spec(p, config_file="z.json5") == SessionSpec(config_file="z.json5")
    assert client_spec(p, connect="tcp/h:1", config_file="z.json5").connect == ("tcp/h:1",)


def test_zenoh_config_defaults_and_file(tmp_path: Path) -> None:
    config = zenoh_config(SessionSpec(listen=("tcp/127.0.0.1:1234",)))
    assert '"tcp/127.0.0.1:1234"' in config.get_json("listen/endpoints")
    assert config.get_json("scouting/multicast/enabled") == "false"
    assert config.get_json("mode") == '"peer"'
    file = tmp_path / "z.json5"
    file.write_text('{ mode: "client", connect: { endpoints: ["tcp/10.1.1.1:7447"] } }')
    config = zenoh_config(SessionSpec(config_file=str(file)))
    assert config.get_json("mode") == '"client"'
    assert "10.1.1.1" in config.get_json("connect/endpoints")
    config = zenoh_config(SessionSpec(config_file=str(file), connect=("tcp/10.2.2.2:7447",)))
    assert "10.2.2.2" in config.get_json("connect/endpoints")


def test_zenoh_config_errors(tmp_path: Path) -> None:
    with pytest.raises(TelemetryConfigError, match="no such file"):
        zenoh_config(SessionSpec(config_file=str(tmp_path / "missing.json5")))
    bad = tmp_path / "bad.json5"
    bad.write_text("{ mode: ")
    with pytest.raises(TelemetryConfigError, match="bad.json5"):
        zenoh_config(SessionSpec(config_file=str(bad)))
