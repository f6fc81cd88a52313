"""``omnid run``'s service options are config keys: each reaches the daemon's configuration
through ``config.override`` and says so (source "command line"), in the debug log too."""

from __future__ import annotations

import logging
import re
from typing import Any

import pytest

from omnid.cli import build_parser
from omnid.cli import run as run_cli
from omnid.daemon.composition import DaemonSetup


def test_service_flags_name_the_command_line_as_their_source(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    seen: list[DaemonSetup] = []

    def capture(setup: DaemonSetup) -> int:  # the daemon itself is not what is tested here
        seen.append(setup)
        return 0

    monkeypatch.setattr(run_cli, "run_daemon", capture)
    args = build_parser().parse_args(
        [
            "run",
            "--preset",
            "none",
            "--interface",
            "virtual",
            "--channel",
            "sources-test",
            "--socketcand",
            "127.0.0.1:0",
            "--foxglove",
            "127.0.0.1:0",
            "--allow-control",
            "--robot",
            "rover",
            "--no-telemetry",
            "-v",
        ]
    )
    with caplog.at_level(logging.DEBUG, logger="omnid"):
        assert args.handler(args) == 0
    (setup,) = seen
    config: Any = setup.config
    for key, value in [
        ("socketcand.listen", "127.0.0.1:0"),
        ("foxglove.listen", "127.0.0.1:0"),
        ("telemetry.allow_control", True),
        ("telemetry.robot_name", "rover"),
        ("bus.channel", "sources-test"),
    ]:
        assert (config.value(key), config.source(key)) == (value, "command line"), key
    assert config.source("daemon.lockstep") == "default"
    logged = "\n".join(r.getMessage() for r in caplog.records)
    # the logged configuration: [socketcand] and [foxglove] listen, each from the command line
    assert len(re.findall(r'^listen = "127\.0\.0\.1:0"\s+# command line$', logged, re.M)) == 2
    assert re.search(r"^allow_control = true\s+# command line$", logged, re.M)
    assert {type(s).__name__ for s in setup.services} == {"SocketcandService", "FoxgloveService"}
