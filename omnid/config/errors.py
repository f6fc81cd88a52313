"""The one error type of configuration loading; the command line exits with code 2 on it."""

from __future__ import annotations

from omnid.errors import ConfigurationError


class ConfigError(ConfigurationError):
    """Unusable configuration: names the origin, the key, the value and what is allowed."""

    def __init__(
        self,
        message: str,
        *,
        origin: str = "",
        key: str = "",
        value: object = None,
        allowed: str = "",
    ) -> None:
        self.origin = origin
        self.key = key
        self.value = value
        self.allowed = allowed
        super().__init__(message)


def describe_origin(source: str) -> str:
    """Human name of a source tag: ``file:/p`` -> ``/p``, ``env:X`` -> ``environment X``."""
    kind, _, rest = source.partition(":")
    if kind == "file":
        return rest
    if kind == "env":
        return f"environment {rest}"
    if kind == "preset":
        return f"preset {rest!r}"
    return source
