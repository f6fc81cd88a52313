"""Telemetry of a team: one :class:`TelemetryService` per robot on one zenoh session.

Robot ``b`` publishes ``omnid/b/state`` and ``omnid/b/events`` and answers ``omnid/b/**``
(queries and control) exactly as a single robot does under its ``telemetry.robot_name``.
"""

from __future__ import annotations

from collections.abc import Sequence

import zenoh

from omnid.daemon.service import ServiceContext, ServiceStartError
from omnid.telemetry.service import TelemetryService
from omnid.telemetry.session import SessionSpec, TelemetryConfigError, open_session


class TeamTelemetry:
    """A :class:`~omnid.daemon.service.Service` holding each robot's telemetry service."""

    name = "telemetry"

    def __init__(self, members: Sequence[TelemetryService], spec: SessionSpec | None) -> None:
        self.members = tuple(members)
        self.spec = spec
        self._session: zenoh.Session | None = None

    def member(self, robot: str) -> TelemetryService:
        """The service of robot ``robot`` (KeyError naming the team otherwise)."""
        for svc in self.members:
            if svc.params.robot_name == robot:
                return svc
        names = ", ".join(svc.params.robot_name for svc in self.members)
        raise KeyError(f"no robot {robot!r} in the team ({names})")

    async def start(self, ctx: ServiceContext) -> None:
        """Open the one session, then start every robot's service on it."""
        if self.spec is not None:
            try:
                self._session = open_session(self.spec)
            except TelemetryConfigError as exc:
                raise ServiceStartError(
                    f"telemetry: {exc}\n  fix: give this daemon its own endpoint "
                    "(--zenoh-listen) or run it with --no-telemetry"
                ) from exc
        started: list[TelemetryService] = []
        try:
            for svc in self.members:
                svc.shared_session = self._session
                await svc.start(ctx)
                started.append(svc)
        except BaseException:
            for svc in reversed(started):
                await svc.close()
            self._close_session()
            raise

    def after_tick(self, t_s: float) -> None:
        """Each robot's after_tick (scenario events, state records at the state rate)."""
        for svc in self.members:
            svc.after_tick(t_s)

    async def close(self) -> None:
        """Close every robot's service, then the session."""
        for svc in reversed(self.members):
            await svc.close()
        self._close_session()

    def _close_session(self) -> None:
        if self._session is not None:
            self._session.close()
            self._session = None
