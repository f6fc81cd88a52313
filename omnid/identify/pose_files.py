"""Reading pose logs: a CSV, a pose topic of an MCAP file, or a ROS 2 bag (rosbags).

Supported message types (the schema name as the file gives it):

- poses: ``foxglove.PoseInFrame``, ``foxglove.PosesInFrame`` (its first pose; protobuf or JSON),
  ``geometry_msgs/msg/PoseStamped``, ``geometry_msgs/msg/PoseWithCovarianceStamped``,
  ``nav_msgs/msg/Odometry`` (ROS 2, CDR);
- transforms (one child frame of them): ``foxglove.FrameTransform``, ``foxglove.FrameTransforms``,
  ``geometry_msgs/msg/TransformStamped``, ``tf2_msgs/msg/TFMessage``;
- ``omnid.Signals`` (JSON, ``omnid record``'s signal topic: ``t_s`` and ``pose``).

Time of a pose: the message's own stamp (ROS ``header.stamp``, Foxglove ``timestamp``), the
instant the pose was measured; a topic with any zero stamp falls back to the file's log
(receive) time, with a warning. Heading is the yaw of the orientation quaternion.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from omnid.errors import UsageError
from omnid.identify.logs import PoseLog, read_pose_csv

#: message types holding one pose per message, and where the pose is
POSE_TYPES: dict[str, tuple[str, ...]] = {
    "foxglove.PoseInFrame": ("pose",),
    "foxglove.PosesInFrame": ("poses",),
    "geometry_msgs/msg/PoseStamped": ("pose",),
    "geometry_msgs/msg/PoseWithCovarianceStamped": ("pose", "pose"),
    "nav_msgs/msg/Odometry": ("pose", "pose"),
}
#: message types holding transforms (of several child frames): used for one child frame
TRANSFORM_TYPES = (
    "foxglove.FrameTransform",
    "foxglove.FrameTransforms",
    "geometry_msgs/msg/TransformStamped",
    "tf2_msgs/msg/TFMessage",
)
SIGNALS_TYPE = "omnid.Signals"
_ROS_MSG_ENCODINGS = ("ros2msg", "ros2idl")


@dataclass(frozen=True)
class PoseOptions:
    """How to read and place a pose log: ``topic``, transform ``frame``, clock ``offset_s``."""

    topic: str | None = None
    frame: str | None = None
    offset_s: float = 0.0


#: the defaults: the only pose topic, the only child frame, no clock offset
DEFAULT_POSE_OPTIONS = PoseOptions()


@dataclass(frozen=True)
class _Sample:
    stamp_ns: int
    log_ns: int
    x: float
    y: float
    heading: float


def yaw(x: float, y: float, z: float, w: float) -> float:
    """The rotation about z of quaternion (x, y, z, w), rad (ZYX Euler yaw; any norm).

    >>> round(yaw(0.0, 0.0, math.sin(0.25), math.cos(0.25)), 12)
    0.5
    """
    return math.atan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)


def read_poses(path: Path, options: PoseOptions = DEFAULT_POSE_OPTIONS) -> PoseLog:
    """The poses of ``path``: a ROS 2 bag folder (or its ``.db3`` / ``.mcap`` file), an MCAP
    file, or a CSV ``t,x,y,heading``; times in s of the file's own clock."""
    if path.is_dir() or path.suffix.lower() == ".db3":
        return _read_bag(path, options)
    if path.suffix.lower() == ".mcap":
        return _read_mcap(path, options)
    if options.topic is not None or options.frame is not None:
        raise UsageError(f"{path}: --pose-topic and --pose-frame apply to MCAP files and bags")
    return read_pose_csv(path)


def type_kind(msgtype: str) -> str | None:
    """``pose``, ``transform``, ``signals`` or None (not a pose source)."""
    if msgtype in POSE_TYPES:
        return "pose"
    if msgtype in TRANSFORM_TYPES:
        return "transform"
    return "signals" if msgtype == SIGNALS_TYPE else None


def choose_topic(path: Path, topics: dict[str, str], wanted: str | None) -> str:
    """The topic to read, of ``topics`` (topic -> message type): ``wanted``, or the only pose
    topic (or, without one, the only transform / signals topic); else a :class:`UsageError`
    listing the candidates."""
    readable = {t: m for t, m in sorted(topics.items()) if type_kind(m) is not None}
    listing = ", ".join(f"{t} ({m})" for t, m in readable.items()) or "none"
    if wanted is not None:
        if wanted not in topics:
            raise UsageError(
                f"{path}: no topic {wanted!r}; the pose topics are: {listing}"
                + ("" if readable else f" (all topics: {', '.join(sorted(topics)) or 'none'})")
            )
        if wanted not in readable:
            raise UsageError(
                f"{path}: topic {wanted} has type {topics[wanted]}, not a pose type; "
                f"the pose topics are: {listing}"
            )
        return wanted
    poses = [t for t, m in readable.items() if type_kind(m) == "pose"]
    candidates = poses or list(readable)
    if len(candidates) == 1:
        return candidates[0]
    if not candidates:
        raise UsageError(
            f"{path}: no pose topic (types read: {', '.join((*POSE_TYPES, *TRANSFORM_TYPES))}, "
            f"{SIGNALS_TYPE}); the topics are: "
            + (", ".join(f"{t} ({m})" for t, m in sorted(topics.items())) or "none")
        )
    raise UsageError(f"{path}: several pose topics, choose one with --pose-topic: {listing}")


# --- field access across ROS (attributes), protobuf (attributes) and JSON (dicts) messages


def _field(obj: Any, name: str) -> Any:
    if isinstance(obj, dict):
        return obj.get(name)
    return getattr(obj, name, None)


def _stamp_ns(stamp: Any) -> int:
    """ns of a ROS (sec, nanosec), protobuf (seconds, nanos) or Foxglove JSON (sec, nsec) time."""
    if stamp is None:
        return 0
    sec = _field(stamp, "sec")
    if sec is None:
        sec = _field(stamp, "seconds")
    ns = next((v for k in ("nanosec", "nanos", "nsec") if (v := _field(stamp, k)) is not None), 0)
    return int(sec or 0) * 1_000_000_000 + int(ns)


def _xy_yaw(position: Any, rotation: Any) -> tuple[float, float, float]:
    q = [float(_field(rotation, k) or 0.0) for k in ("x", "y", "z", "w")]
    if not any(q):  # an all-zero quaternion (a JSON message without orientation)
        raise ValueError("orientation quaternion is all zero")
    return float(_field(position, "x") or 0.0), float(_field(position, "y") or 0.0), yaw(*q)


def _stamp_of(msg: Any) -> int:
    header = _field(msg, "header")
    return _stamp_ns(_field(header, "stamp") if header is not None else _field(msg, "timestamp"))


def _transforms(msg: Any, msgtype: str) -> Iterator[tuple[str, int, Any, Any]]:
    """(child frame, stamp ns, translation, rotation) of every transform of ``msg``."""
    items = _field(msg, "transforms") if msgtype.endswith(("Transforms", "TFMessage")) else [msg]
    for tf in items or ():
        inner = _field(tf, "transform")
        body = inner if inner is not None else tf
        yield (
            str(_field(tf, "child_frame_id")),
            _stamp_of(tf),
            _field(body, "translation"),
            _field(body, "rotation"),
        )


def _samples(
    msgtype: str, messages: Iterable[tuple[int, Any]], frame: str | None, where: str
) -> tuple[list[_Sample], list[str]]:
    """The samples of one topic's decoded ``(log ns, message)``; warnings. ``where`` names the
    topic in errors."""
    out: list[_Sample] = []
    warnings: list[str] = []
    kind = type_kind(msgtype)
    children: set[str] = set()
    several = 0
    for log_ns, msg in messages:
        if kind == "signals":
            p = msg["pose"]
            t_ns = round(float(msg["t_s"]) * 1e9)
            out.append(_Sample(t_ns, log_ns, p["x_m"], p["y_m"], p["heading_rad"]))
        elif kind == "pose":
            pose = msg
            for name in POSE_TYPES[msgtype]:
                pose = _field(pose, name)
            if msgtype == "foxglove.PosesInFrame":
                several += len(pose) > 1
                if not pose:
                    continue
                pose = pose[0]
            x, y, h = _xy_yaw(_field(pose, "position"), _field(pose, "orientation"))
            out.append(_Sample(_stamp_of(msg), log_ns, x, y, h))
        else:
            for child, stamp, translation, rotation in _transforms(msg, msgtype):
                children.add(child)
                if frame is None or child == frame:
                    x, y, h = _xy_yaw(translation, rotation)
                    out.append(_Sample(stamp, log_ns, x, y, h))
            if frame is None and len(children) > 1:
                raise UsageError(
                    f"{where} holds the transforms of several frames "
                    f"({', '.join(sorted(children))}): choose one with --pose-frame"
                )
    if kind == "transform" and frame is not None and not out:
        raise UsageError(
            f"{where} has no transform of child frame {frame!r} "
            f"(its frames: {', '.join(sorted(children)) or 'none'})"
        )
    if several:
        warnings.append(f"{where}: {several} messages hold several poses; the first is used")
    return out, warnings


def _pose_log(
    path: Path, topic: str, msgtype: str, samples: list[_Sample], extra: list[str]
) -> PoseLog:
    if len(samples) < 2:
        raise UsageError(f"{path}: topic {topic} holds {len(samples)} pose(s); at least two needed")
    warnings = list(extra)
    if all(s.stamp_ns > 0 for s in samples):
        t_ns, clock = np.array([s.stamp_ns for s in samples]), "message stamps"
    else:
        t_ns, clock = np.array([s.log_ns for s in samples]), "log (receive) times"
        warnings.append(f"{topic}: messages without a stamp; the file's log times are used")
    t = (t_ns // 1_000_000_000).astype(np.float64) + (t_ns % 1_000_000_000) * 1e-9
    order = np.argsort(t, kind="stable")
    t = t[order]
    keep = np.concatenate(([True], np.diff(t) > 0))
    if not np.all(keep):
        warnings.append(f"{topic}: {np.count_nonzero(~keep)} poses with a repeated time dropped")
    xyh = np.array([[s.x, s.y, s.heading] for s in samples], dtype=np.float64)[order][keep]
    if not np.all(np.isfinite(xyh)):
        raise UsageError(f"{path}: topic {topic} holds non-finite poses")
    return PoseLog(
        t[keep],
        xyh[:, 0],
        xyh[:, 1],
        np.unwrap(xyh[:, 2]),
        source=f"{path.name} topic {topic} ({msgtype}), {clock}",
        warnings=tuple(warnings),
    )


# --- MCAP files (the mcap package; protobuf by mcap-protobuf-support, CDR by rosbags)


def _read_mcap(path: Path, options: PoseOptions) -> PoseLog:
    try:
        from mcap.reader import make_reader
    except ImportError:  # pragma: no cover - the identify extra
        raise UsageError(f"{path}: reading MCAP needs the mcap package: pip install mcap") from None
    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None:
                raise UsageError(f"{path}: the MCAP file has no summary (recover it first)")
            types = {}
            for ch in summary.channels.values():
                schema = summary.schemas.get(ch.schema_id)
                types[ch.topic] = schema.name if schema is not None else ""
            topic = choose_topic(path, types, options.topic)
            msgtype = types[topic]
            decoded = _decoded_mcap(reader, topic)
            samples, warnings = _samples(msgtype, decoded, options.frame, f"{path}: topic {topic}")
    except UsageError:
        raise
    except OSError as exc:
        raise UsageError(f"{path}: cannot read: {exc}") from None
    except Exception as exc:  # noqa: BLE001 - mcap, protobuf and rosbags raise their own kinds
        raise UsageError(f"{path}: cannot read its pose messages: {exc}") from None
    return _pose_log(path, topic, msgtype, samples, warnings)


def _decoded_mcap(reader: Any, topic: str) -> Iterator[tuple[int, Any]]:
    decoders: dict[int, Callable[[bytes], Any]] = {}
    for schema, channel, message in reader.iter_messages(topics=[topic]):
        decode = decoders.get(channel.id)
        if decode is None:
            decode = decoders[channel.id] = _mcap_decoder(schema, channel.message_encoding)
        yield message.log_time, decode(message.data)


def _mcap_decoder(schema: Any, encoding: str) -> Callable[[bytes], Any]:
    if encoding == "json":
        return json.loads
    if encoding == "protobuf":
        try:
            from mcap_protobuf.decoder import DecoderFactory
        except ImportError:  # pragma: no cover - the identify extra
            raise UsageError(
                "protobuf MCAP messages need mcap-protobuf-support: pip install 'omnid[identify]'"
            ) from None
        decoder = DecoderFactory().decoder_for(encoding, schema)
        if decoder is None:
            raise UsageError(f"no protobuf schema for {schema.name if schema else 'the channel'}")
        return decoder
    if encoding == "cdr" and schema is not None and schema.encoding in _ROS_MSG_ENCODINGS:
        typestore = _ros_typestore(schema.name, schema.data.decode(), schema.encoding)
        return lambda data: typestore.deserialize_cdr(data, schema.name)
    raise UsageError(f"message encoding {encoding!r} is not read (json, protobuf, cdr are)")


def _ros_typestore(name: str, definition: str, encoding: str) -> Any:
    """A rosbags typestore that knows ``name`` (from the file's definition, else ROS 2's)."""
    from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    try:
        if encoding == "ros2msg":
            store.register(get_types_from_msg(definition, name))
        else:
            store.register(get_types_from_idl(definition))
    except Exception:  # noqa: BLE001 - an unparsable embedded definition: the standard types
        store = get_typestore(Stores.LATEST)
    return store


# --- ROS 2 bags (rosbags' AnyReader: sqlite3 and mcap storage)


def _read_bag(path: Path, options: PoseOptions) -> PoseLog:
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:  # pragma: no cover - the identify extra
        raise UsageError(f"{path}: a ROS 2 bag needs rosbags: pip install rosbags") from None
    if path.is_dir() and not (path / "metadata.yaml").is_file():
        raise UsageError(f"{path}: a ROS 2 bag folder holds a metadata.yaml; this one does not")
    try:
        with AnyReader([path], default_typestore=get_typestore(Stores.LATEST)) as reader:
            types = {c.topic: c.msgtype for c in reader.connections}
            topic = choose_topic(path, types, options.topic)
            connections = [c for c in reader.connections if c.topic == topic]
            decoded = (
                (int(ts), reader.deserialize(raw, c.msgtype))
                for c, ts, raw in reader.messages(connections=connections)
            )
            samples, warnings = _samples(
                types[topic], decoded, options.frame, f"{path}: topic {topic}"
            )
    except UsageError:
        raise
    except Exception as exc:  # noqa: BLE001 - rosbags raises its own kinds for a damaged bag
        raise UsageError(f"{path}: not a readable ROS 2 bag: {exc}") from None
    return _pose_log(path, topic, types[topic], samples, warnings)
