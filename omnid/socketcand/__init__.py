"""A socketcand server in ``omnid run``: the bus over TCP, in linux-can/socketcand's protocol.

``lines`` (commands and frame lines) and ``stream`` (cutting a byte stream into elements) are
pure; ``server`` runs the TCP server on its own thread, loop and python-can bus; ``service``
and ``provider`` plug it into the daemon. This package init stays light so the config
registry can import :class:`SocketcandParams` cheaply.
"""

from omnid.socketcand.params import DEFAULT_PORT, SocketcandParams

__all__ = ["DEFAULT_PORT", "SocketcandParams"]
