"""``omnid query SELECTOR``: ask a running daemon for its latest values over zenoh."""

from __future__ import annotations

import argparse
import json
from typing import Any

from omnid.cli.commands import SUMMARIES
from omnid.cli.options import add_command, add_config_args
from omnid.cli.telemetry_options import params_from_args
from omnid.errors import OperationError, UsageError
from omnid.telemetry.client import (
    add_zenoh_args,
    decode_value,
    robot_name,
    session_spec,
)
from omnid.telemetry.session import open_session


def add_parser(subparsers: Any) -> None:
    """Register ``omnid query``."""
    parser = add_command(
        subparsers,
        "query",
        SUMMARIES["query"],
        "Send a zenoh query and print one JSON object per reply and line: "
        '{"key": ..., "value": ...}. A SELECTOR without the omnid/ prefix is taken relative '
        "to omnid/<robot>/. Keys: state, info, params, events, counters, world (on a field: "
        "docs/field.md). Exit 1 when no "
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
    """Print the replies; 0 if at least one and no error, else raises (exit 1)."""
    params = params_from_args(args)
    selector = full_selector(args.selector, robot_name(args, params))
    session = open_session(session_spec(args, params, daemon=False))
    replies = errors = 0
    with session:
        try:
            handler = session.get(selector, timeout=args.timeout)
        except Exception as exc:  # zenoh.ZError: bad key expression
            raise UsageError(f"selector {selector!r}: {exc}") from exc
        for reply in handler:
            if reply.ok is not None:
                line = {"key": str(reply.ok.key_expr), "value": decode_value(reply.ok)}
            else:
                errors += 1
                line = {"key": selector, "error": decode_value(reply.err)}
            replies += 1
            print(json.dumps(line), flush=True)
    if replies == 0:
        raise OperationError(f"no reply to {selector} (is omnid run up and reachable?)")
    if errors:
        raise OperationError(f"{errors} of {replies} replies to {selector} were errors")
    return 0
