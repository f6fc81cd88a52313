"""The narrow view of one robot of a physics batch, as the firmware of its three nodes sees it.

Wheel ``w`` (0, 1, 2) is driven by node ``w + 1``. The view writes set points and fault inputs
into the :class:`~omnid.physics.Robots` arrays of row ``index`` and reads measurements from
them; it never advances the physics.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from omnid.physics.params import per_wheel

if TYPE_CHECKING:
    from omnid.physics import Robots
    from omnid.physics.world import World

WHEELS = 3


class DriveView:
    """Read/write access to the drive arrays of robot ``index`` of ``robots``."""

    def __init__(self, robots: Robots, index: int = 0) -> None:
        count = int(robots.target_motor_radps.shape[0])
        if not 0 <= index < count:
            raise IndexError(f"robot index {index} outside the batch of {count}")
        self.robots = robots
        self.index = index
        # views of this robot's rows, read every tick (the arrays live as long as ``robots``)
        self._temps = robots.temperature_c[index]
        self._counts = robots.encoder_count[index]
        self._speeds = robots.measured_motor_radps[index]
        self._currents = robots.current_a[index]

    @property
    def world(self) -> World | None:
        """The world around the robots (field, ball), or None in empty space."""
        world: World | None = self.robots._world
        return world

    # set points and firmware settings -----------------------------------------------------
    def set_target_motor_radps(self, wheel: int, value: float) -> None:
        """Set speed at the motor shaft used by the physics PID."""
        self.robots.target_motor_radps[self.index, wheel] = value

    def set_mode(self, wheel: int, mode: int) -> None:
        """Physics bridge mode: ``omnid.physics.MODE_FREE``, ``MODE_SPEED``, ``MODE_BRAKE`` or
        ``MODE_TORQUE``."""
        self.robots.mode[self.index, wheel] = mode

    def mode(self, wheel: int) -> int:
        """The physics bridge mode of ``wheel`` (``omnid.physics.MODE_*``)."""
        return int(self.robots.mode[self.index, wheel])

    def target_motor_radps(self, wheel: int) -> float:
        """The set speed currently in the physics."""
        return float(self.robots.target_motor_radps[self.index, wheel])

    def set_target_current_a(self, wheel: int, value: float) -> None:
        """Current target of the torque mode's current loop, A."""
        self.robots.target_current_a[self.index, wheel] = value

    def target_current_a(self, wheel: int) -> float:
        """The current target currently in the physics, A."""
        return float(self.robots.target_current_a[self.index, wheel])

    def torque_constant_nm_per_a(self, wheel: int) -> float:
        """Torque constant k_t of ``wheel``'s motor, N m/A (``motor.torque_constant_nm_per_a``)."""
        return per_wheel(self.robots.params(self.index).motor.torque_constant_nm_per_a)[wheel]

    def gain(self, wheel: int, name: str) -> float:
        """PID gain ``name`` ("kp", "ki" or "kd") of ``wheel``."""
        return float(getattr(self.robots, name)[self.index, wheel])

    def set_gain(self, wheel: int, name: str, value: float) -> None:
        """Set PID gain ``name`` ("kp", "ki" or "kd") of ``wheel``."""
        getattr(self.robots, name)[self.index, wheel] = value

    def current_limit_a(self, wheel: int) -> float:
        """Motor current limit of ``wheel``, A."""
        return float(self.robots.current_limit_a[self.index, wheel])

    def set_current_limit_a(self, wheel: int, value: float) -> None:
        """Set the motor current limit of ``wheel``, A."""
        self.robots.current_limit_a[self.index, wheel] = value

    # fault inputs -------------------------------------------------------------------------
    def encoder_stuck(self, wheel: int) -> bool:
        """Whether the encoder of ``wheel`` has stopped counting (a broken line)."""
        return bool(self.robots.encoder_stuck[self.index, wheel])

    def set_encoder_stuck(self, wheel: int, stuck: bool) -> None:
        """Inject or remove a stuck encoder."""
        self.robots.encoder_stuck[self.index, wheel] = stuck

    def open_circuit(self, wheel: int) -> bool:
        """Whether the motor winding of ``wheel`` is disconnected."""
        return bool(self.robots.open_circuit[self.index, wheel])

    def set_open_circuit(self, wheel: int, open_: bool) -> None:
        """Inject or remove an open motor circuit."""
        self.robots.open_circuit[self.index, wheel] = open_

    # measurements -------------------------------------------------------------------------
    def motor_radps(self, wheel: int) -> float:
        """True motor shaft speed (physics state), rad/s."""
        return float(self.robots.motor_radps[self.index, wheel])

    def measured_motor_radps(self, wheel: int) -> float:
        """Encoder-based motor speed as the firmware measures it, rad/s."""
        return float(self.robots.measured_motor_radps[self.index, wheel])

    def current_a(self, wheel: int) -> float:
        """Motor current, A."""
        return float(self.robots.current_a[self.index, wheel])

    def voltage_v(self, wheel: int) -> float:
        """Terminal voltage, V."""
        return float(self.robots.voltage_v[self.index, wheel])

    def temperature_c(self, wheel: int) -> float:
        """Winding temperature, degC."""
        return float(self.robots.temperature_c[self.index, wheel])

    def encoder_count(self, wheel: int) -> int:
        """Unwrapped encoder count of the physics (quantised, with encoder faults applied)."""
        return int(self.robots.encoder_count[self.index, wheel])

    def current_limited(self, wheel: int) -> bool:
        """Whether the current limit clamped the controller output in the last period."""
        return bool(self.robots.current_limited[self.index, wheel])

    def voltage_saturated(self, wheel: int) -> bool:
        """Whether the controller output hit the supply voltage in the last period."""
        return bool(self.robots.voltage_saturated[self.index, wheel])

    def supply_voltage_v(self) -> float:
        """Supply voltage of the motor bridges, V (``motor.supply_voltage_v``)."""
        return float(self.robots.params(self.index).motor.supply_voltage_v)

    def temperature_limit_c(self) -> float:
        """Winding temperature at which the firmware trips (``thermal.limit_c``), degC."""
        return float(self.robots.params(self.index).thermal.limit_c)

    def temperatures_c(self) -> list[float]:
        """Winding temperatures of all wheels at once, degC."""
        return self._temps.tolist()

    def feedback_rows(self) -> tuple[list[int], list[float], list[float]]:
        """Encoder counts, measured speeds (rad/s) and currents (A) of all wheels at once."""
        return self._counts.tolist(), self._speeds.tolist(), self._currents.tolist()
