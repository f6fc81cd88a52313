"""``omnid control NAME key=value...``: a control request to a running daemon over zenoh."""

from __future__ import annotations

import argparse
import json
from typing import Any

from omnid.cli.commands import SUMMARIES
from omnid.cli.options import add_command, add_config_args
from omnid.cli.telemetry_options import params_from_args
from omnid.errors import OperationError
from omnid.telemetry.client import (
    add_zenoh_args,
    decode_value,
    parse_assignments,
    robot_name,
    session_spec,
)
from omnid.telemetry.requests import CONTROL_NAMES
from omnid.telemetry.session import open_session


def add_parser(subparsers: Any) -> None:
    """Register ``omnid control``."""
    parser = add_command(
        subparsers,
        "control",
        SUMMARIES["control"],
        "Send a control request (a zenoh query on omnid/<robot>/control/NAME with a JSON "
        "payload built from key=value items; values are JSON, else strings). The daemon "
        "refuses unless it runs with --allow-control. Exit 0 when applied, 1 when refused "
        "or unanswered, 2 on bad usage.",
        [
            "omnid control friction mu_max=0.4 model=atan",
            "omnid control load extra_mass_kg=0.45",
            "omnid control load normal_forces_n=[60,50,55]",
            "omnid control pose x_m=0 y_m=0 heading_rad=0",
            "omnid control ball x_m=9 vx_mps=4   (on a field: docs/field.md)",
            "omnid control fault kind=encoder_stuck wheel=2",
            "omnid control fault kind=encoder_stuck wheel=2 active=false",
            "omnid control fault kind=frame_drop rate=0.05",
        ],
    )
    parser.add_argument(
        "name", choices=CONTROL_NAMES, metavar="NAME", help="one of " + ", ".join(CONTROL_NAMES)
    )
    parser.add_argument("items", nargs="*", metavar="KEY=VALUE", help="request fields")
    parser.add_argument(
        "--timeout",
        type=float,
        default=2.0,
        metavar="S",
        help="seconds to wait for the reply (default 2)",
    )
    add_zenoh_args(parser)
    add_config_args(parser)
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Send the request; print the daemon's answer as JSON (a refusal or no answer raises)."""
    params = params_from_args(args)
    payload = parse_assignments(args.items)
    key = f"omnid/{robot_name(args, params)}/control/{args.name}"
    with open_session(session_spec(args, params, daemon=False)) as session:
        replies = list(session.get(key, payload=json.dumps(payload).encode(), timeout=args.timeout))
    for reply in replies:
        if reply.ok is not None:
            print(json.dumps(decode_value(reply.ok)))
            return 0
        raise OperationError(refusal_text(decode_value(reply.err)))
    raise OperationError(f"no reply to {key} (is omnid run up and reachable?)")


def refusal_text(answer: Any) -> str:
    """The daemon's reason for a refusal: its ``{"error": ...}`` text, else the answer as JSON.

    >>> refusal_text({"error": "control is disabled"})
    'control is disabled'
    >>> refusal_text([1, 2])
    'refused: [1, 2]'
    """
    if isinstance(answer, dict) and isinstance(answer.get("error"), str) and answer["error"]:
        return str(answer["error"])
    return f"refused: {json.dumps(answer)}"
