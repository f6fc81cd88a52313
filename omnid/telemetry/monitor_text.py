"""Text rendering of a state record for ``omnid monitor`` (pure: record in, text out)."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

from omnid.telemetry.record import flag_names

_HEADER = (
    f"{'wheel':>5} {'slip m/s':>9} {'force N':>8} {'load N':>7} {'motor rad/s':>11} "
    f"{'current A':>9} {'volt V':>7} {'temp C':>7} {'state':>9}  flags"
)


def _num(value: Any, width: int, digits: int) -> str:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return f"{'-':>{width}}"
    return f"{value:>{width}.{digits}f}"


def render(
    robot: str,
    record: dict[str, Any] | None,
    events: Iterable[dict[str, Any]] = (),
    alive: bool | None = None,
    age_s: float | None = None,
) -> str:
    """The monitor screen: header, pose and twist, per-wheel table, last events."""
    status = {True: "alive", False: "not seen", None: "?"}[alive]
    lines = [
        f"omnid monitor  robot {robot}  daemon {status}"
        + (f"  last record {age_s:.1f} s ago" if age_s is not None and age_s > 1.0 else "")
    ]
    if record is None:
        lines.append(f"waiting for omnid/{robot}/state ...")
    else:
        lines += _state_lines(record)
    recent = list(events)[-5:]
    if recent:
        lines.append("")
        lines.append("recent events:")
        lines += [f"  {_event_text(e)}" for e in recent]
    return "\n".join(lines)


def _state_lines(record: dict[str, Any]) -> list[str]:
    pose, twist = record.get("pose", {}), record.get("twist", {})
    heading = pose.get("heading_rad")
    heading_deg = math.degrees(heading) if isinstance(heading, (int, float)) else None
    lines = [
        f"t = {_num(record.get('t_s'), 0, 3).strip()} s",
        f"pose   x {_num(pose.get('x_m'), 8, 3)} m   y {_num(pose.get('y_m'), 8, 3)} m   "
        f"heading {_num(heading_deg, 7, 1)} deg",
        f"twist vx {_num(twist.get('vx_mps'), 8, 3)} m/s vy {_num(twist.get('vy_mps'), 8, 3)} m/s "
        f"omega {_num(twist.get('omega_radps'), 7, 3)} rad/s",
        "",
        _HEADER,
    ]
    for i, w in enumerate(record.get("wheels", []), start=1):
        errors = w.get("errors", 0)
        flags = ",".join(flag_names(errors)) if isinstance(errors, int) else "?"
        lines.append(
            f"{i:>5} {_num(w.get('slip_mps'), 9, 3)} {_num(w.get('force_n'), 8, 2)} "
            f"{_num(w.get('normal_force_n'), 7, 1)} {_num(w.get('motor_radps'), 11, 1)} "
            f"{_num(w.get('current_a'), 9, 2)} {_num(w.get('voltage_v'), 7, 2)} "
            f"{_num(w.get('temperature_c'), 7, 1)} {str(w.get('state', '?')):>9}  {flags or '-'}"
        )
    return lines


def _event_text(event: dict[str, Any], width: int = 110) -> str:
    t = event.get("t_s")
    rest = {k: v for k, v in event.items() if k not in ("t_s", "kind", "source")}
    change = rest.pop("change", None)
    if isinstance(change, dict):
        rest.update({k: v for k, v in change.items() if k not in ("control", "active_faults")})
    body = " ".join(f"{k}={v}" for k, v in rest.items())
    return f"{_num(t, 9, 3)} s  {event.get('kind', '?')}  {body}"[:width]
