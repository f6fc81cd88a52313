"""A trace's Foxglove messages encoded in bulk (numba): pose, transform and scene as protobuf.

``omnid simulate`` writes ``trace.mcap`` from a whole trace at once. Building the SDK's
message objects (:mod:`omnid.foxglove.scene`) costs about 0.4 ms per pose instant in Python;
here one kernel call writes every due row's three messages into one buffer. The bytes are the
SDK's own: proto3 as its encoder writes it (fields in number order, zeros and empty strings left
out, ``-0.0`` too), so the same record gives the same message either way (tested byte for byte
against ``scene.py``). The messages assume what a trace always has: three wheels, every value
finite or replaced by 0 as ``scene.py`` does.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from omnid.physics.jit import jit

#: columns of the ``rows`` array the kernel reads, in this order
ROW_COLUMNS = (
    "x_m",
    "y_m",
    "heading_rad",
    "force1_n",
    "force2_n",
    "force3_n",
    "slip1_mps",
    "slip2_mps",
    "slip3_mps",
)
#: upper bounds of one message, bytes, besides its strings: a double field takes 9, a nested
#: message 3 more than its fields, a timestamp at most 20, so a pose 81, a transform 71 and a
#: scene (seven arrows, three cubes, a cylinder, the field's line loop) 1,687
_POSE_BYTES, _TF_BYTES, _SCENE_BYTES = 128, 128, 2048


@jit()
def _varint(buf, pos, v):
    while v >= 128:
        buf[pos] = (v & 127) | 128
        v >>= 7
        pos += 1
    buf[pos] = v
    return pos + 1


@jit()
def _double(buf, pos, field, v, f8, b8):
    """A double field; proto3 leaves a zero out (``-0.0`` compares equal, and so goes too)."""
    if v == 0.0:
        return pos
    buf[pos] = (field << 3) | 1
    f8[0] = v
    for i in range(8):
        buf[pos + 1 + i] = b8[i]
    return pos + 9


@jit()
def _string(buf, pos, field, text):
    if text.shape[0] == 0:
        return pos
    buf[pos] = (field << 3) | 2
    pos = _varint(buf, pos + 1, text.shape[0])
    for i in range(text.shape[0]):
        buf[pos + i] = text[i]
    return pos + text.shape[0]


@jit()
def _open(buf, pos, field):
    """Start a nested message: its tag and two bytes reserved for its length."""
    buf[pos] = (field << 3) | 2
    return pos + 3


@jit()
def _close(buf, start, pos):
    """End the nested message begun at ``start``: write its length (one or two bytes)."""
    n = pos - start
    if n < 128:
        for i in range(start, pos):
            buf[i - 1] = buf[i]
        buf[start - 2] = n
        return pos - 1
    buf[start - 2] = (n & 127) | 128
    buf[start - 1] = n >> 7
    return pos


@jit()
def _timestamp(buf, pos, field, ns):
    start = _open(buf, pos, field)
    pos = start
    sec = ns // 1_000_000_000
    nanos = ns % 1_000_000_000
    if sec != 0:
        buf[pos] = 8
        pos = _varint(buf, pos + 1, sec)
    if nanos != 0:
        buf[pos] = 16
        pos = _varint(buf, pos + 1, nanos)
    return _close(buf, start, pos)


@jit()
def _vector(buf, pos, field, x, y, z, f8, b8):
    start = _open(buf, pos, field)
    pos = _double(buf, start, 1, x, f8, b8)
    pos = _double(buf, pos, 2, y, f8, b8)
    pos = _double(buf, pos, 3, z, f8, b8)
    return _close(buf, start, pos)


@jit()
def _yaw(buf, pos, field, angle, f8, b8):
    """The rotation by ``angle`` about z (x = y = 0)."""
    start = _open(buf, pos, field)
    pos = _double(buf, start, 3, math.sin(angle / 2), f8, b8)
    pos = _double(buf, pos, 4, math.cos(angle / 2), f8, b8)
    return _close(buf, start, pos)


@jit()
def _pose(buf, pos, field, x, y, z, angle, f8, b8):
    start = _open(buf, pos, field)
    pos = _vector(buf, start, 1, x, y, z, f8, b8)
    pos = _yaw(buf, pos, 2, angle, f8, b8)
    return _close(buf, start, pos)


@jit()
def _color(buf, pos, field, colours, k, f8, b8):
    start = _open(buf, pos, field)
    pos = start
    for c in range(4):
        pos = _double(buf, pos, c + 1, colours[k, c], f8, b8)
    return _close(buf, start, pos)


@jit()
def _arrow(buf, pos, x, y, direction, length, colours, k, f8, b8):
    """An arrow of signed ``length`` along ``direction`` (SceneEntity field 7); none when ~0."""
    if abs(length) < 1e-4:
        return pos
    angle = direction if length > 0 else direction + math.pi
    length = abs(length)
    head = min(0.06, 0.4 * length)
    start = _open(buf, pos, 7)
    pos = _pose(buf, start, 1, x, y, 0.06, angle, f8, b8)
    pos = _double(buf, pos, 2, length - head, f8, b8)
    pos = _double(buf, pos, 3, 0.015, f8, b8)
    pos = _double(buf, pos, 4, head, f8, b8)
    pos = _double(buf, pos, 5, 0.04, f8, b8)
    pos = _color(buf, pos, 6, colours, k, f8, b8)
    return _close(buf, start, pos)


@jit()
def _num(v):
    return v if math.isfinite(v) else 0.0


@jit()
def _robot_entity(buf, pos, ns, row, shape, colours, scales, body, entity, f8, b8):
    """SceneUpdate field 2: the robot in its body frame (``scene.robot_entity``)."""
    r = shape[3]
    wheel_r = shape[4]
    start = _open(buf, pos, 2)
    pos = _timestamp(buf, start, 1, ns)
    pos = _string(buf, pos, 2, body)
    pos = _string(buf, pos, 3, entity)
    buf[pos] = 40  # frame_locked = true
    buf[pos + 1] = 1
    pos = _arrow(buf, pos + 2, 0.0, 0.0, 0.0, 0.8 * r, colours, 0, f8, b8)
    for j in range(3):
        angle = shape[j]
        x, y = r * math.cos(angle), r * math.sin(angle)
        drive = angle + math.pi / 2
        pos = _arrow(buf, pos, x, y, drive, scales[0] * _num(row[3 + j]), colours, 2, f8, b8)
        pos = _arrow(buf, pos, x, y, drive, scales[1] * _num(row[6 + j]), colours, 3, f8, b8)
    for j in range(3):
        angle = shape[j]
        x, y = r * math.cos(angle), r * math.sin(angle)
        cube = _open(buf, pos, 8)
        pos = _pose(buf, cube, 1, x, y, wheel_r, angle + math.pi / 2, f8, b8)
        pos = _vector(buf, pos, 2, 2 * wheel_r, 0.03, 2 * wheel_r, f8, b8)
        pos = _color(buf, pos, 3, colours, 1, f8, b8)
        pos = _close(buf, cube, pos)
    cyl = _open(buf, pos, 10)
    pos = _pose(buf, cyl, 1, 0.0, 0.0, 0.03, 0.0, f8, b8)
    pos = _vector(buf, pos, 2, 2 * r, 2 * r, 0.06, f8, b8)
    pos = _double(buf, pos, 3, 1.0, f8, b8)
    pos = _double(buf, pos, 4, 1.0, f8, b8)
    pos = _color(buf, pos, 5, colours, 0, f8, b8)
    pos = _close(buf, cyl, pos)
    return _close(buf, start, pos)


@jit()
def _field_entity(buf, pos, ns, corners, colours, frame, f8, b8):
    """SceneUpdate field 2: the field outline (``scene.field_entity``)."""
    start = _open(buf, pos, 2)
    pos = _timestamp(buf, start, 1, ns)
    pos = _string(buf, pos, 2, frame)
    pos = _string(buf, pos, 3, frame)  # its id is "field" too
    line = _open(buf, pos, 11)
    buf[line] = 8  # type = LINE_LOOP (1)
    buf[line + 1] = 1
    pos = _double(buf, line + 2, 3, 0.03, f8, b8)
    for c in range(4):
        pos = _vector(buf, pos, 5, corners[c, 0], corners[c, 1], 0.0, f8, b8)
    pos = _color(buf, pos, 6, colours, 4, f8, b8)
    pos = _close(buf, line, pos)
    return _close(buf, start, pos)


@jit()
def encode_pose_messages(ns, rows, shape, corners, colours, scales, frame, body, entity, out):
    """PoseInFrame, FrameTransform and SceneUpdate of every row, into ``out``'s buffers.

    ``out`` is (pose, tf, scene) buffers, each with an end offset per row in ``ends``
    (ends[kind, k]: one past the last byte of message k). ``rows`` are :data:`ROW_COLUMNS`.
    """
    pose_buf, tf_buf, scene_buf, ends = out
    f8 = np.empty(1, dtype=np.float64)
    b8 = f8.view(np.uint8)
    p0 = p1 = p2 = 0
    for k in range(rows.shape[0]):
        row = rows[k]
        x, y, heading = _num(row[0]), _num(row[1]), _num(row[2])
        p0 = _timestamp(pose_buf, p0, 1, ns[k])
        p0 = _string(pose_buf, p0, 2, frame)
        p0 = _pose(pose_buf, p0, 3, x, y, 0.0, heading, f8, b8)
        ends[0, k] = p0
        p1 = _timestamp(tf_buf, p1, 1, ns[k])
        p1 = _string(tf_buf, p1, 2, frame)
        p1 = _string(tf_buf, p1, 3, body)
        p1 = _vector(tf_buf, p1, 4, x, y, 0.0, f8, b8)
        p1 = _yaw(tf_buf, p1, 5, heading, f8, b8)
        ends[1, k] = p1
        p2 = _robot_entity(scene_buf, p2, ns[k], row, shape, colours, scales, body, entity, f8, b8)
        p2 = _field_entity(scene_buf, p2, ns[k], corners, colours, frame, f8, b8)
        ends[2, k] = p2


def _ascii(text: str) -> NDArray[np.uint8]:
    return np.frombuffer(text.encode("utf-8"), dtype=np.uint8).copy()


def pose_messages(
    ns: NDArray[np.int64],
    rows: NDArray[np.float64],
    robot: str,
    shape: tuple[tuple[float, float, float], float, float],
    field: tuple[tuple[float, float], tuple[float, float]],
) -> tuple[list[bytes], list[bytes], list[bytes]]:
    """(pose, transform, scene) message bytes of each row (log times ``ns``, :data:`ROW_COLUMNS`).

    ``shape`` is (wheel angles, wheel distance, wheel radius) as :class:`scene.RobotShape`.
    """
    from omnid.foxglove import scene
    from omnid.foxglove.signals import FIELD_FRAME, body_frame

    n = rows.shape[0]
    if rows.ndim != 2 or rows.shape[1] != len(ROW_COLUMNS) or ns.shape != (n,):
        raise ValueError(f"pose_messages: rows (n, {len(ROW_COLUMNS)}) and ns (n,) expected")
    frame, body, entity = _ascii(FIELD_FRAME), _ascii(body_frame(robot)), _ascii(f"{robot}/robot")
    strings = 2 * (frame.size + body.size + entity.size) + 16
    angles, distance, radius = shape
    shape_row = np.array([*angles, distance, radius], dtype=np.float64)
    (x0, y0), (x1, y1) = field
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)
    colours = np.array(scene.COLOURS_RGBA, dtype=np.float64)
    scales = np.array([scene.FORCE_SCALE_M_PER_N, scene.SLIP_SCALE_M_PER_MPS])
    ends = np.zeros((3, n), dtype=np.int64)
    bufs = (
        np.empty(n * (_POSE_BYTES + strings), dtype=np.uint8),
        np.empty(n * (_TF_BYTES + strings), dtype=np.uint8),
        np.empty(n * (_SCENE_BYTES + strings), dtype=np.uint8),
        ends,
    )
    encode_pose_messages(
        np.ascontiguousarray(ns, dtype=np.int64),
        np.ascontiguousarray(rows, dtype=np.float64),
        shape_row,
        corners,
        colours,
        scales,
        frame,
        body,
        entity,
        bufs,
    )
    out: list[list[bytes]] = []
    for kind in range(3):
        data = bufs[kind].tobytes()
        cuts = [0, *ends[kind].tolist()]
        out.append([data[cuts[k] : cuts[k + 1]] for k in range(n)])
    return out[0], out[1], out[2]


@jit()
def join_json(slots, lengths, null, pieces, piece_ends, width):
    """Rows of ``width`` formatted values, piece ``i`` before value ``i`` and the last piece
    after the row; a ``null`` value is written ``null``. Returns (text, end offset per row)."""
    rows = lengths.shape[0] // width
    total = 0
    for k in range(lengths.shape[0]):
        total += 4 if null[k] else lengths[k]
    total += rows * piece_ends[-1]
    text = np.empty(total, dtype=np.uint8)
    ends = np.empty(rows, dtype=np.int64)
    pos = 0
    for r in range(rows):
        start = 0
        for i in range(width + 1):
            for c in range(start, piece_ends[i]):
                text[pos] = pieces[c]
                pos += 1
            start = piece_ends[i]
            if i == width:
                break
            k = r * width + i
            if null[k]:
                text[pos] = 110  # n
                text[pos + 1] = 117  # u
                text[pos + 2] = 108  # l
                text[pos + 3] = 108  # l
                pos += 4
            else:
                for c in range(lengths[k]):
                    text[pos] = slots[k, c]
                    pos += 1
        ends[r] = pos
    return text, ends


def signals_template(command: dict[str, float] | None) -> tuple[list[str], list[str]]:
    """(trace columns, text pieces) of the signal message (:func:`signals.signals_message`) of a
    trace row: piece ``i`` goes before the value of column ``i``, the last after the row.

    >>> columns, pieces = signals_template({"vx_mps": 1.0, "vy_mps": 0.0, "omega_radps": 0.0})
    >>> columns[:2], pieces[:2]
    (['t_s', 'x_m'], ['{"t_s":', ',"pose":{"x_m":'])
    >>> pieces[-1]
    '}],"command":{"vx_mps":1.0,"vy_mps":0.0,"omega_radps":0.0}}'
    """
    import json
    import re

    from omnid.foxglove.offline import trace_record
    from omnid.foxglove.signals import signals_message
    from omnid.trace import TRACE_COLUMNS

    markers = {name: np.array([f"@@{k}@@"], dtype=object) for k, name in enumerate(TRACE_COLUMNS)}
    record = trace_record(markers, 0, convert=str)
    text = json.dumps(signals_message(record, command), separators=(",", ":"))
    parts = re.split(r'"@@(\d+)@@"', text)
    pieces, order = parts[0::2], [TRACE_COLUMNS[int(k)] for k in parts[1::2]]
    return order, pieces


def signals_messages(
    columns: dict[str, NDArray[np.float64]], rows: NDArray[np.intp], command: dict[str, float]
) -> list[bytes]:
    """The signal message (JSON) of each of ``rows`` of a trace, numbers as ``%.9g`` (the
    trace.csv's text; a non-finite number is ``null``)."""
    from omnid.offline.csv_text import format_values

    order, pieces = signals_template(command)
    table = np.stack([columns[name][rows] for name in order], axis=1)
    values = np.ascontiguousarray(table, dtype=np.float64).ravel()
    slots, lengths = format_values(values)
    encoded = [piece.encode("utf-8") for piece in pieces]
    piece_ends = np.cumsum([len(piece) for piece in encoded]).astype(np.int64)
    flat = np.frombuffer(b"".join(encoded), dtype=np.uint8)
    text, ends = join_json(slots, lengths, ~np.isfinite(values), flat, piece_ends, len(order))
    data = text.tobytes()
    cuts = [0, *ends.tolist()]
    return [data[cuts[k] : cuts[k + 1]] for k in range(len(rows))]


@jit()
def _due(t, period_s, tolerance_s, out):
    next_s = t[0]
    for k in range(t.shape[0]):
        if t[k] + tolerance_s < next_s:
            out[k] = False
            continue
        out[k] = True
        next_s += period_s
        if next_s <= t[k]:
            next_s = t[k] + period_s


def due_rows(t_s: NDArray[np.float64], rate_hz: float) -> NDArray[np.intp]:
    """Indices of the rows a :class:`signals.Decimator` started at ``t_s[0]`` lets through.

    >>> due_rows(np.array([0.0, 0.01, 0.02, 0.03, 0.04]), 50.0).tolist()
    [0, 2, 4]
    """
    from omnid.foxglove.signals import _TIME_TOLERANCE_S

    t = np.ascontiguousarray(t_s, dtype=np.float64)
    if t.size == 0:
        return np.zeros(0, dtype=np.intp)
    out = np.empty(t.size, dtype=np.bool_)
    _due(t, 1.0 / rate_hz, _TIME_TOLERANCE_S, out)
    return np.flatnonzero(out)


def log_times_ns(t_s: NDArray[np.float64]) -> NDArray[np.int64]:
    """:func:`signals.log_time_ns` of every value (round half to even, clipped at 0)."""
    return np.maximum(np.rint(np.asarray(t_s, dtype=np.float64) * 1e9), 0.0).astype(np.int64)
