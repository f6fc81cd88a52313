"""The ``telemetry`` config section: zenoh endpoints, key prefix, state rate, control switch."""

from __future__ import annotations

from dataclasses import dataclass

from omnid.schema import ParameterError, check_fields, param

#: characters zenoh reserves in key expressions; a robot name is one key chunk
_KEY_RESERVED = set("/*$?#")


def split_endpoints(text: str) -> list[str]:
    """``"tcp/a:1, tcp/b:2"`` -> ``["tcp/a:1", "tcp/b:2"]``; empty text gives no endpoint."""
    return [part.strip() for part in text.split(",") if part.strip()]


def check_robot_name(key: str, name: str) -> None:
    """Raise :class:`ParameterError` unless ``name`` is one non-empty zenoh key chunk."""
    if not name or _KEY_RESERVED & set(name) or name != name.strip():
        raise ParameterError(key, name, "a non-empty name without spaces around it or / * $ ? #")


@dataclass(frozen=True)
class TelemetryParams:
    """Ground truth over zenoh: where to listen, what to publish, whether control is allowed."""

    enabled: bool = param(True, unit="-", doc="open a zenoh session in omnid run")
    robot_name: str = param("robot1", unit="-", doc="key prefix omnid/<robot_name>/")
    state_rate_hz: float = param(
        100.0, unit="Hz", gt=0.0, doc="state records per second, at most controller.rate_hz"
    )
    encoding: str = param("json", unit="-", choices=("json", "binary"), doc="state record encoding")
    listen: str = param(
        "tcp/127.0.0.1:7448", unit="-", doc="comma-separated zenoh endpoints to listen on"
    )
    connect: str = param("", unit="-", doc="comma-separated zenoh endpoints to connect to")
    zenoh_config_file: str = param(
        "", unit="-", doc="zenoh JSON5 config file used as the base of the session config"
    )
    multicast_scouting: bool = param(False, unit="-", doc="zenoh multicast scouting")
    allow_control: bool = param(
        False, unit="-", doc="accept control requests (friction, load, pose, fault)"
    )
    queue_length: int = param(
        8, unit="records", ge=1, le=10000, doc="drop-oldest buffer in front of the zenoh thread"
    )
    event_history: int = param(
        100, unit="events", ge=0, le=100000, doc="recent events kept for queries"
    )

    def validate(self) -> None:
        """Check every field; the robot name must be a single zenoh key chunk."""
        check_fields(self, "telemetry")
        check_robot_name("telemetry.robot_name", self.robot_name)
        for key in ("listen", "connect"):
            for endpoint in split_endpoints(getattr(self, key)):
                if "/" not in endpoint:
                    raise ParameterError(
                        f"telemetry.{key}", endpoint, "zenoh endpoints like tcp/127.0.0.1:7448"
                    )
