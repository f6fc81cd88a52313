"""The telemetry section for the client commands (query, control, monitor, record)."""

from __future__ import annotations

import argparse

from omnid.cli.options import config_from_args
from omnid.telemetry.params import TelemetryParams


def params_from_args(args: argparse.Namespace) -> TelemetryParams:
    """The ``telemetry`` section of the configuration the config options select."""
    return config_from_args(args).build(TelemetryParams)
