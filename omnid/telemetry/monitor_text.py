"""Text rendering of a state record for ``omnid monitor`` (pure: record in, text out)."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

from omnid.telemetry.state_record import flag_names

_HEADER = (
    f"{'wheel':>5} {'slip m/s':>9} {'force N':>8} {'load N':>7} {'motor rad/s':>11} "
    f"{'current A':>9} {'volt V':>7} {'temp C':>7} {'state':>9}  flags"
)


def _num(value: Any, width: int, digits: int) -> str:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return f"{'-':>{width}}"
    return f"{value:>{width}.{digits}f}"


def wrapped_deg(angle_rad: float) -> float:
    """An angle in degrees in (-180, 180]: the display form of the unwrapped ``heading_rad``.

    >>> [round(wrapped_deg(math.radians(d)), 6) for d in (2912.1, 180.0, -180.0, -190.0, 540.0)]
    [32.1, 180.0, 180.0, 170.0, 180.0]
    """
    deg = math.fmod(math.degrees(angle_rad), 360.0)
    if deg > 180.0:
        return deg - 360.0
    if deg <= -180.0:
        return deg + 360.0
    return deg


def render(
    robot: str,
    record: dict[str, Any] | None,
    events: Iterable[dict[str, Any]] = (),
    alive: bool | None = None,
    age_s: float | None = None,
    trail: Sequence[tuple[float, float]] = (),
    world: dict[str, Any] | None = None,
) -> str:
    """The monitor screen: header, pose and twist, the ball on a field, the field drawing,
    per-wheel table, last events."""
    status = {True: "alive", False: "not seen", None: "?"}[alive]
    lines = [
        f"omnid monitor  robot {robot}  daemon {status}"
        + (f"  last record {age_s:.1f} s ago" if age_s is not None and age_s > 1.0 else "")
    ]
    if record is None:
        lines.append(f"waiting for omnid/{robot}/state ...")
    else:
        ball = (world or {}).get("ball")
        lines += _state_lines(record, trail, ball if isinstance(ball, dict) else None)
    recent = list(events)[-5:]
    if recent:
        lines.append("")
        lines.append("recent events:")
        lines += [f"  {_event_text(e)}" for e in recent]
    return "\n".join(lines)


def _state_lines(
    record: dict[str, Any],
    trail: Sequence[tuple[float, float]],
    ball: dict[str, Any] | None = None,
) -> list[str]:
    pose, twist = record.get("pose", {}), record.get("twist", {})
    heading = pose.get("heading_rad")
    # the record keeps the integrated heading (turns add up); shown wrapped to (-180, 180]
    heading_deg = wrapped_deg(heading) if isinstance(heading, (int, float)) else None
    lines = [
        f"t = {_num(record.get('t_s'), 0, 3).strip()} s",
        f"pose   x {_num(pose.get('x_m'), 8, 3)} m   y {_num(pose.get('y_m'), 8, 3)} m   "
        f"heading {_num(heading_deg, 7, 1)} deg",
        f"twist vx {_num(twist.get('vx_mps'), 8, 3)} m/s vy {_num(twist.get('vy_mps'), 8, 3)} m/s "
        f"omega {_num(twist.get('omega_radps'), 7, 3)} rad/s",
        *(
            []
            if ball is None
            else [
                f"ball   x {_num(ball.get('x_m'), 8, 3)} m   y {_num(ball.get('y_m'), 8, 3)} m   "
                f"z {_num(ball.get('z_m'), 6, 3)} m   speed "
                f"{_num(math.hypot(ball.get('vx_mps', 0.0), ball.get('vy_mps', 0.0)), 6, 2)} m/s"
                + ("   IN GOAL" if ball.get("in_goal") else "")
            ]
        ),
        "",
        *field_lines(record, trail, ball),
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


_ARROWS = "→↗↑↖←↙↓↘"


def field_lines(
    record: dict[str, Any],
    trail: Sequence[tuple[float, float]] = (),
    ball: dict[str, Any] | None = None,
    width: int = 41,
    height: int = 11,
) -> list[str]:
    """A small text drawing of the field: the origin ``o``, the trail ``.``, the robot as an
    arrow along its heading, the ball ``*`` on a field; the box spans them all (equal scales:
    a character cell is about twice as high as wide).

    >>> print("\\n".join(field_lines({"pose": {"x_m": 1.0, "y_m": 0.0, "heading_rad": 0.0}},
    ...                               width=11, height=3)))
    field  x -0.3 .. 1.3 m  y -0.3 .. 0.3 m
    +-----------+
    |           |
    |  o     →  |
    |           |
    +-----------+
    """
    pose = record.get("pose", {})
    x, y, h = (pose.get(k) for k in ("x_m", "y_m", "heading_rad"))
    if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in (x, y, h)):
        return ["field  (no pose)"]
    spot = None
    if ball is not None and all(
        isinstance(ball.get(k), (int, float)) and math.isfinite(ball[k]) for k in ("x_m", "y_m")
    ):
        spot = (float(ball["x_m"]), float(ball["y_m"]))
    extra = [spot] if spot is not None else []
    xs = [0.0, float(x), *(p[0] for p in trail), *(p[0] for p in extra)]
    ys = [0.0, float(y), *(p[1] for p in trail), *(p[1] for p in extra)]
    cx, cy = (max(xs) + min(xs)) / 2, (max(ys) + min(ys)) / 2
    # metres per column; a row is two columns high
    scale = max((max(xs) - min(xs)) / (width - 3), (max(ys) - min(ys)) / (2 * (height - 1)), 0.05)
    scale *= 1.25

    def cell(px: float, py: float) -> tuple[int, int]:
        col = round((px - cx) / scale + (width - 1) / 2)
        row = round((height - 1) / 2 - (py - cy) / (2 * scale))
        return min(max(row, 0), height - 1), min(max(col, 0), width - 1)

    grid = [[" "] * width for _ in range(height)]
    for px, py in trail:
        r, c = cell(px, py)
        grid[r][c] = "."
    r, c = cell(0.0, 0.0)
    grid[r][c] = "o"
    if spot is not None:
        r, c = cell(*spot)
        grid[r][c] = "*"
    r, c = cell(float(x), float(y))
    grid[r][c] = _ARROWS[round(float(h) / (math.pi / 4)) % 8]
    half_w, half_h = (width - 1) / 2 * scale, (height - 1) * scale
    head = (
        f"field  x {cx - half_w:.1f} .. {cx + half_w:.1f} m  "
        f"y {cy - half_h:.1f} .. {cy + half_h:.1f} m"
    )
    border = "+" + "-" * width + "+"
    return [head, border, *("|" + "".join(row) + "|" for row in grid), border]
