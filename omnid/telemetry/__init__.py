"""Ground truth over zenoh: state records, events, queries, control requests and scenarios.

Import the zenoh-using pieces from their modules (``omnid.telemetry.service``); this package
init stays light so the config registry can import :class:`TelemetryParams` cheaply.
"""

from omnid.telemetry.params import TelemetryParams

__all__ = ["TelemetryParams"]
