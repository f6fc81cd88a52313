"""zenoh session configuration: peer mode, loopback listen, multicast scouting off by default."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import zenoh

from omnid.errors import OperationError
from omnid.telemetry.params import TelemetryParams, split_endpoints


class TelemetryConfigError(OperationError, ValueError):
    """The zenoh session cannot be configured (bad file, bad endpoint)."""


@dataclass(frozen=True)
class SessionSpec:
    """What a session needs: a base config file, endpoints and the scouting switch."""

    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    config_file: str = ""
    multicast_scouting: bool = False


def _file_spec(
    params: TelemetryParams, listen: str | None, connect: str | None, config_file: str | None
) -> SessionSpec | None:
    """With a zenoh config file: its endpoints, unless the flags name others; else None."""
    file = params.zenoh_config_file if config_file is None else config_file
    if not file:
        return None
    return SessionSpec(
        tuple(split_endpoints(listen or "")), tuple(split_endpoints(connect or "")), file
    )


def daemon_spec(
    params: TelemetryParams,
    listen: str | None = None,
    connect: str | None = None,
    config_file: str | None = None,
) -> SessionSpec:
    """The daemon's session: listens where the config says; flags override the config.

    With a zenoh config file, its endpoints are used unless the flags name others.
    """
    file_spec = _file_spec(params, listen, connect, config_file)
    if file_spec is not None:
        return file_spec
    return SessionSpec(
        listen=tuple(split_endpoints(params.listen if listen is None else listen)),
        connect=tuple(split_endpoints(params.connect if connect is None else connect)),
        multicast_scouting=params.multicast_scouting,
    )


def client_spec(
    params: TelemetryParams,
    listen: str | None = None,
    connect: str | None = None,
    config_file: str | None = None,
) -> SessionSpec:
    """A client command's session: connects to where the daemon listens, listens nowhere.

    With a zenoh config file, its endpoints are used unless the flags name others.
    """
    file_spec = _file_spec(params, listen, connect, config_file)
    if file_spec is not None:
        return file_spec
    default_connect = params.connect or params.listen
    return SessionSpec(
        listen=tuple(split_endpoints(listen or "")),
        connect=tuple(split_endpoints(default_connect if connect is None else connect)),
        multicast_scouting=params.multicast_scouting,
    )


def zenoh_config(spec: SessionSpec) -> zenoh.Config:
    """Build the zenoh config: the file (if any) first, then mode, endpoints and scouting.

    With a config file, its endpoints are kept unless ``spec`` names some.
    """
    if spec.config_file:
        path = Path(spec.config_file)
        if not path.is_file():
            raise TelemetryConfigError(f"zenoh config file {path}: no such file")
        try:
            config = zenoh.Config.from_file(str(path))
        except Exception as exc:  # zenoh raises ZError with a parse message
            raise TelemetryConfigError(f"zenoh config file {path}: {exc}") from exc
    else:
        config = zenoh.Config()
        config.insert_json5("mode", json.dumps("peer"))
        config.insert_json5("listen/endpoints", json.dumps(list(spec.listen)))
        config.insert_json5("connect/endpoints", json.dumps(list(spec.connect)))
        config.insert_json5("scouting/multicast/enabled", json.dumps(spec.multicast_scouting))
        return config
    _insert(config, "listen/endpoints", list(spec.listen), keep_if_empty=True)
    _insert(config, "connect/endpoints", list(spec.connect), keep_if_empty=True)
    return config


def _insert(config: zenoh.Config, key: str, value: list[str], keep_if_empty: bool) -> None:
    if value or not keep_if_empty:
        try:
            config.insert_json5(key, json.dumps(value))
        except Exception as exc:
            raise TelemetryConfigError(f"zenoh {key} = {value}: {exc}") from exc


def open_session(spec: SessionSpec) -> zenoh.Session:
    """Open a zenoh session; a bad endpoint (e.g. port in use) is a :class:`TelemetryConfigError`.

    Open it after any fork: a session inherited across ``fork()`` is dead.
    """
    config = zenoh_config(spec)
    try:
        return zenoh.open(config)
    except Exception as exc:
        where = ", ".join(spec.listen) or "no endpoint"
        reason = re.sub(r" at /\S+\.rs:\d+\.?", "", str(exc))  # zenoh appends Rust source paths
        raise TelemetryConfigError(f"cannot open zenoh session (listen {where}): {reason}") from exc
