"""``omnid cia402``: the CANopen profile's object dictionary (EDS) for a master's tools."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from omnid.cli.commands import SUMMARIES
from omnid.cli.options import add_command


def add_parser(subparsers: Any) -> None:
    """Register ``omnid cia402 eds|objects``."""
    parser = add_command(
        subparsers,
        "cia402",
        SUMMARIES["cia402"],
        "The object dictionary every emulated node answers: `eds` prints the EDS file "
        "(load it in a CANopen master: canopen.import_od, network.add_node(id, path)); "
        "`objects` prints it as a Markdown table.",
        [
            "omnid cia402 eds > omnid.eds",
            "omnid cia402 objects",
        ],
    )
    parser.add_argument("what", choices=("eds", "objects"), help="what to print")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Print the EDS or its table to stdout."""
    from omnid.cli.od_table import markdown_table
    from omnid.protocol.canopen.eds import ObjectDictionary
    from omnid.protocol.files import cia402_eds_text

    text = cia402_eds_text()
    if args.what == "eds":
        sys.stdout.write(text)
    else:
        od1 = ObjectDictionary.from_eds_text(text, 1)
        sys.stdout.write(markdown_table(od1, ObjectDictionary.from_eds_text(text, 2)))
    return 0
