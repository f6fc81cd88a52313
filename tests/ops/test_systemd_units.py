"""The shipped systemd units: clean `systemd-analyze verify`, hardening score, key directives."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

SYSTEMD_DIR = Path(__file__).resolve().parents[2] / "systemd"
OMNID_UNIT = SYSTEMD_DIR / "omnid@.service"
VCAN_UNIT = SYSTEMD_DIR / "vcan@.service"
INSTALLED_OMNID = "/opt/omnid/bin/omnid"
MAX_EXPOSURE = 2.0

ANALYZE = shutil.which("systemd-analyze")
needs_analyze = pytest.mark.skipif(
    ANALYZE is None,
    reason="systemd-analyze not installed (Debian/Ubuntu: apt-get install systemd)",
)


def directives(path: Path) -> dict[str, dict[str, list[str]]]:
    """Parse a unit file into section -> key -> values in order (keys may repeat)."""
    sections: dict[str, dict[str, list[str]]] = {}
    current: dict[str, list[str]] | None = None
    for raw in path.read_text().splitlines():
        line = raw.strip()
        if not line or line.startswith(("#", ";")):
            continue
        if line.startswith("[") and line.endswith("]"):
            current = sections.setdefault(line[1:-1], {})
            continue
        assert current is not None, f"{path.name}: directive before any section: {line!r}"
        key, sep, value = line.partition("=")
        assert sep, f"{path.name}: not a key=value line: {line!r}"
        current.setdefault(key.strip(), []).append(value.strip())
    return sections


def _analyze(*args: str) -> subprocess.CompletedProcess[str]:
    assert ANALYZE is not None
    return subprocess.run([ANALYZE, *args], capture_output=True, text=True, timeout=60, check=False)


def _verify_copy(tmp_path: Path, unit: Path, name: str) -> subprocess.CompletedProcess[str]:
    """Verify `unit` saved as `name`, with the installed omnid path swapped for a fake.

    `verify` insists that the ExecStart binary exists and is executable; the fake is a
    shell script, and the swap is the only change to the text.
    """
    fake = tmp_path / "bin" / "omnid"
    fake.parent.mkdir(exist_ok=True)
    fake.write_text("#!/bin/sh\nexit 0\n")
    fake.chmod(0o755)
    text = unit.read_text()
    copy = tmp_path / name
    copy.write_text(text.replace(INSTALLED_OMNID, str(fake)))
    return _analyze("verify", "--man=no", str(copy))


@needs_analyze
@pytest.mark.parametrize(
    ("unit", "name"),
    [
        (OMNID_UNIT, "omnid@.service"),
        (OMNID_UNIT, "omnid@vcan0.service"),
        (VCAN_UNIT, "vcan@.service"),
        (VCAN_UNIT, "vcan@vcan1.service"),
    ],
)
def test_unit_verifies_without_any_output(tmp_path: Path, unit: Path, name: str) -> None:
    result = _verify_copy(tmp_path, unit, name)
    assert result.returncode == 0, result.stderr
    assert result.stdout + result.stderr == ""


@needs_analyze
def test_verify_check_does_catch_bad_values(tmp_path: Path) -> None:
    """Guard on the check itself: verify exits 0 on these, so output is what we test."""
    bad = tmp_path / "bad@.service"
    bad.write_text(
        OMNID_UNIT.read_text().replace("Restart=on-failure", "Restart=sometimes")
        + "\n[Service]\nWatchdogSecs=5\n"
    )
    result = _verify_copy(tmp_path, bad, "bad@.service")
    output = result.stdout + result.stderr
    assert "sometimes" in output
    assert "WatchdogSecs" in output


def _exposure(unit: Path) -> float:
    result = _analyze("security", "--offline=yes", "--no-pager", str(unit))
    match = re.search(r"Overall exposure level for \S+: (\d+(?:\.\d+)?)", result.stdout)
    assert match, f"no exposure score in output:\n{result.stdout}\n{result.stderr}"
    return float(match.group(1))


@needs_analyze
def test_omnid_unit_security_exposure_at_most_2() -> None:
    assert _exposure(OMNID_UNIT) <= MAX_EXPOSURE


@needs_analyze
def test_exposure_parser_sees_a_weak_unit(tmp_path: Path) -> None:
    """The same check scores an unhardened unit far above the bar."""
    weak = tmp_path / "weak.service"
    weak.write_text("[Service]\nExecStart=/bin/true\n")
    assert _exposure(weak) > 8.0


def test_omnid_unit_lifecycle_directives() -> None:
    unit = directives(OMNID_UNIT)
    service, head = unit["Service"], unit["Unit"]
    assert service["Type"] == ["notify"]
    assert service["NotifyAccess"] == ["main"]
    assert service["Restart"] == ["on-failure"]
    assert service["RestartPreventExitStatus"] == ["2"]  # config errors do not loop
    watchdog = service["WatchdogSec"][0]
    assert re.fullmatch(r"\d+s", watchdog) and int(watchdog[:-1]) >= 2
    device = "sys-subsystem-net-devices-%i.device"
    assert head["BindsTo"] == [device]
    assert device in head["After"][0].split()
    assert head["AssertPathExists"] == ["/etc/omnid/%i.toml"]
    assert service["ExecStart"] == [
        f"{INSTALLED_OMNID} run --channel %i --config /etc/omnid/%i.toml"
    ]
    assert unit["Install"]["WantedBy"] == ["multi-user.target"]


def test_omnid_unit_hardening_directives() -> None:
    service = directives(OMNID_UNIT)["Service"]
    assert service["DynamicUser"] == ["yes"]
    assert service["CapabilityBoundingSet"] == [""]
    assert service["AmbientCapabilities"] == [""]
    assert service["ProtectSystem"] == ["strict"]
    assert service["ProtectHome"] == ["yes"]
    assert service["PrivateTmp"] == ["yes"]
    assert service["NoNewPrivileges"] == ["yes"]
    families = service["RestrictAddressFamilies"][0].split()
    assert sorted(families) == sorted(["AF_CAN", "AF_NETLINK", "AF_UNIX", "AF_INET", "AF_INET6"])
    assert service["SystemCallFilter"][0] == "@system-service"
    # A private network namespace would hide the CAN interface.
    assert "PrivateNetwork" not in service


def test_vcan_unit_is_a_root_oneshot() -> None:
    unit = directives(VCAN_UNIT)
    service = unit["Service"]
    assert service["Type"] == ["oneshot"]
    assert service["RemainAfterExit"] == ["yes"]
    assert "User" not in service and "DynamicUser" not in service
    assert any("type vcan" in line for line in service["ExecStart"])
    assert service["ExecStop"] == ["/usr/sbin/ip link delete dev %i"]
    assert "omnid@%i.service" in unit["Unit"]["Before"][0].split()
    assert "CAP_NET_ADMIN" in service["CapabilityBoundingSet"][0].split()


def test_networkd_files_create_and_raise_vcan0() -> None:
    netdev = directives(SYSTEMD_DIR / "80-vcan0.netdev")
    assert netdev["NetDev"]["Kind"] == ["vcan"]
    assert netdev["NetDev"]["Name"] == ["vcan0"]
    network = directives(SYSTEMD_DIR / "80-vcan0.network")
    assert network["Match"]["Name"] == ["vcan0"]
    assert network["Link"]["RequiredForOnline"] == ["no"]
    assert network["Link"]["ActivationPolicy"] == ["always-up"]


def test_exec_start_arguments_are_accepted_by_omnid_run() -> None:
    """The unit's command line, with %i = vcan0, parses with the real `omnid` parser."""
    from omnid.cli import build_parser

    exec_start = directives(OMNID_UNIT)["Service"]["ExecStart"][0]
    argv = exec_start.replace("%i", "vcan0").split()[1:]
    args = build_parser().parse_args(argv)
    assert args.command == "run"
    assert args.channel == "vcan0"
    assert [str(p) for p in args.config] == ["/etc/omnid/vcan0.toml"]
