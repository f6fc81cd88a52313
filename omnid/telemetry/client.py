"""Shared pieces of the client commands (query, control, monitor, record) and of ``omnid run``.

Clients connect to where the daemon listens (``telemetry.listen``, default
``tcp/127.0.0.1:7448``) and listen nowhere themselves; the ``--zenoh-*`` flags override it.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import zenoh

from omnid.schema import ParameterError
from omnid.telemetry.params import TelemetryParams, check_robot_name
from omnid.telemetry.session import SessionSpec, client_spec, daemon_spec
from omnid.telemetry.state_record import decode_state


def add_zenoh_args(parser: argparse.ArgumentParser, *, daemon: bool = False) -> None:
    """``--robot``, ``--zenoh-config``, ``--zenoh-listen``, ``--zenoh-connect``."""
    group = parser.add_argument_group(
        "zenoh",
        "default: peer mode, multicast scouting off, "
        + ("listen on tcp/127.0.0.1:7448" if daemon else "connect to tcp/127.0.0.1:7448"),
    )
    if daemon:
        group.add_argument(
            "--robot",
            metavar="NAME[=CHANNEL[@ID_OFFSET]]",
            action="append",
            default=None,
            help="NAME alone: the robot's name, key prefix omnid/NAME/ (default: "
            "telemetry.robot_name); NAME=CHANNEL[@ID_OFFSET], repeatable: a robot of a team "
            "on that channel, keys omnid/NAME/ (docs/team.md)",
        )
    else:
        group.add_argument(
            "--robot",
            metavar="NAME",
            default=None,
            help="robot name, key prefix omnid/NAME/ (default: telemetry.robot_name)",
        )
    group.add_argument(
        "--zenoh-config",
        metavar="FILE",
        default=None,
        help="zenoh JSON5 config file used as the base of the session config",
    )
    group.add_argument(
        "--zenoh-listen",
        metavar="ENDPOINTS",
        default=None,
        help="comma-separated endpoints to listen on (e.g. tcp/0.0.0.0:7448)",
    )
    group.add_argument(
        "--zenoh-connect",
        metavar="ENDPOINTS",
        default=None,
        help="comma-separated endpoints to connect to",
    )


def given_robot_name(args: argparse.Namespace) -> str | None:
    """The robot name given by ``--robot NAME`` (None: not given); a bad name is a
    ConfigError (exit 2)."""
    from omnid.config import ConfigError

    given = args.robot
    if isinstance(given, list):  # omnid run: NAME items; NAME=CHANNEL items are team robots
        names = [item for item in given if "=" not in item]
        if len(names) > 1:
            raise ConfigError(f"--robot {names[1]}: one robot name at most", key="--robot")
        given = names[0] if names else None
    if not given:
        return None
    try:
        check_robot_name("--robot", given)
    except ParameterError as exc:
        raise ConfigError(str(exc), key="--robot", value=given) from exc
    return str(given)


def robot_name(args: argparse.Namespace, params: TelemetryParams) -> str:
    """The robot name from ``--robot`` or the config; a bad name is a ConfigError (exit 2)."""
    return given_robot_name(args) or params.robot_name


def session_spec(args: argparse.Namespace, params: TelemetryParams, *, daemon: bool) -> SessionSpec:
    """The session spec from config and ``--zenoh-*`` flags."""
    make = daemon_spec if daemon else client_spec
    return make(params, args.zenoh_listen, args.zenoh_connect, args.zenoh_config)


def decode_value(sample: Any) -> Any:
    """A sample's (or reply's) payload as JSON-like data: state records of either encoding
    decode to the same object, other JSON as is, anything else as text."""
    payload = sample.payload.to_bytes()
    encoding = str(sample.encoding) if sample.encoding is not None else ""
    if encoding.endswith("omnid.state.v1"):
        return decode_state(payload, encoding)
    try:
        return json.loads(payload)
    except (ValueError, UnicodeDecodeError):
        return payload.decode("utf-8", "replace")


def parse_assignments(items: list[str]) -> dict[str, Any]:
    """``["mu_max=0.4", "curve=atan", "normal_forces_n=[60,50,55]"]`` -> a JSON object.

    Values are JSON when they parse as JSON, strings otherwise.
    """
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise ParameterError("control", item, "key=value items")
        try:
            value: Any = json.loads(text)
        except ValueError:
            value = text
        out[key.strip()] = value
    return out


def wait_alive(session: zenoh.Session, robot: str, timeout_s: float) -> bool:
    """Whether the daemon's liveliness token ``omnid/<robot>/alive`` is seen within the timeout."""
    replies = session.liveliness().get(f"omnid/{robot}/alive", timeout=timeout_s)
    return any(reply.ok is not None for reply in replies)
