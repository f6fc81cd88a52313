"""``omnid query SELECTOR``: ask a running daemon for its latest values over zenoh."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from omnid.cli.options import add_command, add_config_args
from omnid.telemetry.client import (
    add_zenoh_args,
    decode_value,
    params_from_args,
    robot_name,
    session_spec,
)
from omnid.telemetry.session import TelemetryConfigError, open_session


def add_parser(subparsers: Any) -> None:
    """Register ``omnid query``."""
    parser = add_command(
        subparsers,
        "query",
        "print the latest values of a running omnid (zenoh query)",
        "Send a zenoh query and print one JSON object per reply and line: "
        '{"key": ..., "value": ...}. A SELECTOR without the omnid/ prefix is taken relative '
        "to omnid/<robot>/. Keys: state, info, params, events, counters. Exit 1 when no "
        "reply came or a reply was an error.",
        [
            "omnid query",
            "omnid query state",
            "omnid query 'omnid/robot1/**' --timeout 2",
            "omnid query info --zenoh-connect tcp/10.0.0.5:7448",
        ],
    )
    parser.add_argument(
        "selector",
        nargs="?",
        default="**",
        metavar="SELECTOR",
        help="key expression (default: omnid/<robot>/**)",
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=2.0,
        metavar="S",
        help="seconds to wait for replies (default 2)",
    )
    add_zenoh_args(parser)
    add_config_args(parser)
    parser.set_defaults(handler=run)


def full_selector(selector: str, robot: str) -> str:
    """``state`` -> ``omnid/robot1/state``; selectors starting with ``omnid/`` are kept."""
    return selector if selector.startswith("omnid/") else f"omnid/{robot}/{selector}"


def run(args: argparse.Namespace) -> int:
    """Print the replies; 0 if at least one and no error, 1 otherwise."""
    params = params_from_args(args)
    selector = full_selector(args.selector, robot_name(args, params))
    try:
        session = open_session(session_spec(args, params, daemon=False))
    except TelemetryConfigError as exc:
        print(f"omnid: error: {exc}", file=sys.stderr)
        return 1
    replies = errors = 0
    with session:
        try:
            handler = session.get(selector, timeout=args.timeout)
        except Exception as exc:  # zenoh.ZError: bad key expression
            print(f"omnid: error: selector {selector!r}: {exc}", file=sys.stderr)
            return 2
        for reply in handler:
            if reply.ok is not None:
                line = {"key": str(reply.ok.key_expr), "value": decode_value(reply.ok)}
            else:
                errors += 1
                line = {"key": selector, "error": decode_value(reply.err)}
            replies += 1
            print(json.dumps(line), flush=True)
    if replies == 0:
        print(f"omnid: no reply to {selector} (is omnid run up and reachable?)", file=sys.stderr)
    return 0 if replies and not errors else 1
