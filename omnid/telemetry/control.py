"""Applying checked control requests to the live simulation (on the event loop thread).

Every change goes through :meth:`ControlTarget.apply`, which returns what was changed; the
telemetry service logs it and publishes it as an event.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from omnid.schema import ParameterError
from omnid.telemetry.requests import (
    CANOPEN_FAULTS,
    FAULT_PARAMETER,
    WHEEL_FAULTS,
    BallRequest,
    ControlError,
    ControlRequest,
    FaultRequest,
    LoadRequest,
    PoseRequest,
)

if TYPE_CHECKING:
    from omnid.daemon.faults import FaultKnobs
    from omnid.nodes.drive_bank import DriveBank
    from omnid.physics import RobotParams, Robots
    from omnid.physics.world import World


class ControlTarget:
    """One robot of the daemon: physics row ``index``, its node bank and the transport knobs."""

    def __init__(
        self,
        robots: Robots,
        index: int,
        bank: DriveBank,
        faults: FaultKnobs,
        params: RobotParams,
        world: World | None = None,
    ) -> None:
        self.robots = robots
        self.world = world
        self.index = index
        self.bank = bank
        self.faults = faults
        self.base_params = params
        self.params = params  #: the robot's parameters as changed so far
        self.extra_mass_kg = 0.0
        #: active faults, e.g. {"encoder_stuck/2": True, "frame_drop": 0.1}
        self.active_faults: dict[str, Any] = {}

    def apply(self, request: ControlRequest) -> dict[str, Any]:
        """Apply ``request``; raises :class:`ControlError` (and changes nothing) if refused."""
        spec = request.spec
        if request.name == "friction":
            return self._friction(dict(request.changes))
        if isinstance(spec, LoadRequest):
            return self._load(spec, request.changes)
        if isinstance(spec, PoseRequest):
            if self.world is None:
                self.robots.set_pose(self.index, spec.x_m, spec.y_m, spec.heading_rad)
            else:
                self._in_world(
                    lambda w: w.place_robot(self.index, spec.x_m, spec.y_m, spec.heading_rad)
                )
            return request.describe()
        if isinstance(spec, BallRequest):
            if self.world is None:
                raise ControlError("control.ball: this daemon has no world (field.preset none)")
            place = spec
            self._in_world(
                lambda w: w.place_ball(
                    place.x_m,
                    place.y_m,
                    place.vx_mps,
                    place.vy_mps,
                    height_m=place.height_m,
                    vz_mps=place.vz_mps,
                    world=w.world_of(self.index),
                )
            )
            return request.describe()
        if isinstance(spec, FaultRequest):
            self._fault(spec)
            return {**request.describe(), "active_faults": dict(self.active_faults)}
        raise ControlError(f"control {request.name!r} cannot be applied")

    def _in_world(self, change: Callable[[World], None]) -> None:
        from omnid.physics.world import WorldError

        assert self.world is not None
        try:
            change(self.world)
        except WorldError as exc:
            raise ControlError(str(exc)) from exc

    def state(self) -> dict[str, Any]:
        """What control has changed, for the ``omnid/<robot>/params`` query."""
        friction = self.params.friction
        return {
            "friction": dataclasses.asdict(friction),
            "extra_mass_kg": self.extra_mass_kg,
            "mass_kg": float(self.params.robot.mass_kg),
            "normal_forces_n": list(self.params.robot.normal_forces_n),
            "faults": dict(self.active_faults),
        }

    def _set_params(self, new: RobotParams) -> None:
        try:
            new.friction.validate()
            new.robot.validate()
        except ParameterError as exc:
            raise ControlError(str(exc)) from exc
        self.robots.set_params(self.index, new)
        self.params = new

    def _friction(self, changes: dict[str, Any]) -> dict[str, Any]:
        values: dict[str, Any] = {
            k: tuple(v) if isinstance(v, list) else v for k, v in changes.items()
        }
        try:
            friction = dataclasses.replace(self.params.friction, **values)
        except (TypeError, ValueError) as exc:
            raise ControlError(f"friction: {exc}") from exc
        self._set_params(dataclasses.replace(self.params, friction=friction))
        return {"control": "friction", **changes, "friction": dataclasses.asdict(friction)}

    def _load(self, spec: LoadRequest, given: Any) -> dict[str, Any]:
        """Extra mass scales fixed wheel loads with the mass (it sits at the centre of gravity);
        explicit ``normal_forces_n`` replace them."""
        base = self.base_params.robot
        extra = spec.extra_mass_kg if "extra_mass_kg" in given else self.extra_mass_kg
        mass_kg = float(base.mass_kg) + extra
        changes: dict[str, Any] = {"mass_kg": mass_kg}
        if "normal_forces_n" in given:
            changes.update(normal_forces_n=tuple(spec.normal_forces_n), compute_normal_forces=False)
        elif not self.params.robot.compute_normal_forces and "extra_mass_kg" in given:
            scale = mass_kg / (float(self.params.robot.mass_kg) or 1.0)
            changes["normal_forces_n"] = tuple(f * scale for f in self.params.robot.normal_forces_n)
        robot = dataclasses.replace(self.params.robot, **changes)
        self._set_params(dataclasses.replace(self.params, robot=robot))
        self.extra_mass_kg = extra
        return {
            "control": "load",
            "extra_mass_kg": extra,
            "mass_kg": mass_kg,
            "normal_forces_n": list(robot.normal_forces_n),
        }

    def _fault(self, spec: FaultRequest) -> None:
        if spec.kind == "frame_drop":
            self.faults.drop_rate = spec.rate if spec.active else 0.0
            self._mark("frame_drop", spec.rate if spec.active and spec.rate > 0 else None)
            return
        if spec.kind == "frame_delay":
            self.faults.delay_s = spec.delay_s if spec.active else 0.0
            self._mark("frame_delay", spec.delay_s if spec.active and spec.delay_s > 0 else None)
            return
        assert spec.kind in WHEEL_FAULTS
        wheels = range(3) if spec.wheel == 0 else (spec.wheel - 1,)
        for w in wheels:
            self._wheel_fault(spec, w)

    def _wheel_fault(self, spec: FaultRequest, wheel: int) -> None:
        key = f"{spec.kind}/{wheel + 1}"
        if spec.kind == "encoder_noise":
            counts = spec.noise_counts if spec.active else 0.0
            self.robots.encoder_noise_counts[self.index, wheel] = counts
            self._mark(key, counts if counts > 0 else None)
            return
        node = wheel + 1
        name = FAULT_PARAMETER.get(spec.kind) if spec.kind in CANOPEN_FAULTS else None
        params = {name: getattr(spec, name)} if name else {}
        try:
            if spec.active:
                self.bank.inject_fault(node, spec.kind, **params)
            else:
                self.bank.clear_fault(node, spec.kind)
        except ValueError as exc:  # e.g. a CANopen fault on a DBC drive
            raise ControlError(f"control.fault.kind: {exc}") from exc
        one_shot = spec.kind == "restart"  # nothing stays injected
        value = params.get(name, True) if name else True
        self._mark(key, value if spec.active and not one_shot else None)

    def _mark(self, key: str, value: Any) -> None:
        if value is None:
            self.active_faults.pop(key, None)
        else:
            self.active_faults[key] = value
