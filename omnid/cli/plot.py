"""``omnid plot FILE.csv``: the figure of a trace (simulate, record) or of a sweep."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from omnid.cli.commands import SUMMARIES
from omnid.cli.options import UsageError, add_command
from omnid.offline.field_view import field_view_figure
from omnid.offline.figure import PLOT_HINT, sweep_figure, trace_figure
from omnid.offline.metrics import METRIC_COLUMNS
from omnid.offline.sweep_csv import VARIANT_COLUMN, read_sweep_csv
from omnid.trace import read_trace


def add_parser(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "plot",
        SUMMARIES["plot"],
        "Draw the figure of a trace CSV (written by `omnid simulate` or `omnid record`): slip, "
        "traction force, body velocity, wheel speed, path and current; or of a sweep.csv "
        f"(one or two varied keys). Needs matplotlib: {PLOT_HINT}.",
        [
            "omnid plot out/trace.csv",
            "omnid plot run.csv --out run.png",
            "omnid plot out/sweep.csv",
            "omnid plot out/trace.csv --field   # -> out/trace.field.png",
        ],
    )
    parser.add_argument("file", metavar="FILE.csv", type=Path, help="trace or sweep CSV")
    parser.add_argument(
        "--out", metavar="PNG", type=Path, help="output image (default: FILE with .png suffix)"
    )
    parser.add_argument(
        "--field",
        action="store_true",
        help="draw the field view of a trace instead: the path with the robot's outline and "
        "its wheel force arrows at a few instants (default output FILE.field.png)",
    )
    parser.add_argument(
        "--title", metavar="TEXT", default=None, help="figure title (default: the file name)"
    )
    parser.set_defaults(handler=run)


def _first_column(path: Path) -> str:
    try:
        with open(path, encoding="utf-8") as f:
            return f.readline().split(",")[0].strip()
    except (OSError, UnicodeDecodeError) as exc:
        raise UsageError(f"{path}: cannot read: {exc}") from None


def run(args: argparse.Namespace) -> int:
    """Draw the figure; a file that is not a trace or sweep CSV is a usage error (exit 2),
    missing matplotlib a runtime error (exit 1)."""
    path: Path = args.file
    png: Path = args.out or path.with_suffix(".field.png" if args.field else ".png")
    title = args.title or str(path)
    if args.field:
        field_view_figure(read_trace(path), png, f"{title}: field view")
    elif _first_column(path) == VARIANT_COLUMN:
        try:
            keys, columns = read_sweep_csv(path)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        if len(keys) not in (1, 2):
            raise UsageError(f"{path}: {len(keys)} varied keys; a plot needs one or two")
        sweep_figure(keys, columns, [m for m in METRIC_COLUMNS if m in columns], png)
    else:
        trace_figure(read_trace(path), png, title=title)
    print(f"wrote {png}")
    return 0
