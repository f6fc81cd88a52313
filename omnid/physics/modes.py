"""Bridge modes of a wheel, the values of ``Robots.mode`` (the one definition of 0, 1, 2, 3).

The nodes translate the protocol's wire ``Mode`` into these; any other value free-wheels and is
counted in ``Robots.rejected_inputs``.
"""

from __future__ import annotations

#: bridge open: no current, 0 V reported
MODE_FREE = 0
#: speed control: the PID firmware sets the terminal voltage
MODE_SPEED = 1
#: brake: terminals shorted, I = -K_u w / R
MODE_BRAKE = 2
#: torque control: an ideal current loop makes the winding current follow ``target_current_a``
#: within the current limit and the supply voltage (docs/physics.md)
MODE_TORQUE = 3
