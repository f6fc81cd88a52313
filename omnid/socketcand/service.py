"""The socketcand server as a daemon :class:`~omnid.daemon.service.Service`.

Nothing runs on the daemon's loop: ``start`` opens the server (its own thread, loop and bus),
``after_tick`` does nothing, ``close`` stops it and logs its counters.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Sequence

import can

from omnid.daemon.busio import BusSpec
from omnid.daemon.service import ServiceContext, ServiceStartError
from omnid.listen_address import is_loopback
from omnid.socketcand.params import SocketcandParams
from omnid.socketcand.server import SocketcandServer

log = logging.getLogger("omnid.socketcand")


class SocketcandService:
    """Serves the daemon's bus (``spec``, and a team's other channels ``more``) over socketcand
    at ``params.listen``."""

    name = "socketcand"

    def __init__(
        self, params: SocketcandParams, spec: BusSpec, more: Sequence[BusSpec] = ()
    ) -> None:
        self.params = params
        self.server = SocketcandServer(params, spec, more=more)

    @property
    def address(self) -> tuple[str, int]:
        """The bound (host, port), once started."""
        return self.server.address

    async def start(self, ctx: ServiceContext) -> None:
        """Bind and start serving; a taken port is a :class:`ServiceStartError`."""
        try:
            host, port = self.server.start()
        except can.CanError as exc:
            raise ServiceStartError(f"socketcand: cannot open its own bus: {exc}") from exc
        except OSError as exc:
            raise ServiceStartError(
                f"socketcand: cannot listen on {self.params.listen!r} ({exc})\n  fix: another "
                "socketcand or omnid may hold the port; give this daemon its own "
                "(--socketcand 127.0.0.1:29537 or socketcand.listen in its config)"
            ) from exc
        level = logging.INFO if is_loopback(host) else logging.WARNING
        log.log(
            level,
            "socketcand: serving channel %s on %s:%d, no authentication: anyone who can reach "
            "this port can read and send on the bus",
            ", ".join(self.server.channels),
            host,
            port,
        )

    def after_tick(self, t_s: float) -> None:
        """Nothing: the server runs on its own thread."""

    def service_counters(self) -> dict[str, int]:
        """The server's counters (clients, frames, drops, errors)."""
        return self.server.counters()

    async def close(self) -> None:
        """Stop the server (off the daemon's loop) and log its counters."""
        await asyncio.to_thread(self.server.close)
        counters = self.server.counters()
        log.info("socketcand: counters: %s", " ".join(f"{k}={v}" for k, v in counters.items()))
