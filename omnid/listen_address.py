"""``HOST[:PORT]`` of a server omnid runs (socketcand, Foxglove): parsing and loopback checks."""

from __future__ import annotations

import ipaddress

from omnid.schema import ParameterError


def parse_host_port(text: str, key: str, default_port: int) -> tuple[str, int]:
    """``"127.0.0.1:29536"``, ``"[::1]:29536"``, ``"0.0.0.0"`` or ``":29536"`` -> (host, port).

    An empty host is loopback (127.0.0.1); no port is ``default_port``; port 0 asks the system
    for a free one. A bad value is a :class:`ParameterError` naming ``key``.

    >>> parse_host_port("localhost", "k", 80), parse_host_port(":0", "k", 80)
    (('localhost', 80), ('127.0.0.1', 0))
    >>> parse_host_port("[::1]:29537", "k", 80)
    ('::1', 29537)
    """
    host, port = text.strip(), str(default_port)
    if host.startswith("["):
        inner, sep, rest = host[1:].partition("]")
        if not sep or (rest and not rest.startswith(":")):
            raise ParameterError(key, text, "HOST, HOST:PORT or [IPv6]:PORT")
        host, port = inner, rest[1:] or port
    elif host.count(":") == 1:
        host, port = host.split(":")
    elif ":" in host:
        raise ParameterError(key, text, f"an IPv6 address in brackets: [::1]:{default_port}")
    if not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ParameterError(key, text, "a TCP port 0-65535 after the colon")
    return host or "127.0.0.1", int(port)


def is_loopback(host: str) -> bool:
    """Whether ``host`` only reaches this machine (``localhost`` or a loopback address)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False
