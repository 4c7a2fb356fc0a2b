"""A recorded log's replay inputs, read and checked: navigation, USBL and camera fixes,
DVL current, rod tip and controller status, each in time order, with what was wrong.

The file is read record by record (no index needed), so a truncated log gives what it
holds up to the cut. Every problem is counted in `Inputs.warnings` (one line each when
printed) or, when the replay cannot run, raised as a one-line `UserError`: a mapped topic
the log lacks, a type that cannot be read as its input, messages out of order (replayed in
time order), duplicates (dropped), messages missing a field (dropped), a truncated file.
"""

from __future__ import annotations

import json
import struct
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from uuv_casadi.errors import UserError
from uuv_casadi.fieldlog import messages as m
from uuv_casadi.fieldlog.recorder import METADATA, require_mcap
from uuv_casadi.fieldlog.topics import READABLE, TopicMap
from uuv_casadi.guidance.pose_filter import FixSource
from uuv_casadi.model.layout import NAVIGATION


@dataclass(frozen=True)
class RecordedFix:
    """One fix as logged: delivery and stamp [ns], source, relative position [m, NED axes
    from the UUV] or absolute (`absolute`), the mother ship's heading [rad, NED], 1-sigma
    per axis [m] (NaN: not stated). Its detail, if logged, is `Inputs.details`."""

    ns: int
    stamp_ns: int
    source: FixSource
    position_m: np.ndarray
    heading_rad: float
    sigma_m: np.ndarray
    absolute: bool = False


@dataclass
class Inputs:
    """Per input, (log time [ns], value) in time order; `warnings` counts each problem."""

    navigation: list[tuple[int, np.ndarray]] = field(default_factory=list)
    fixes: list[RecordedFix] = field(default_factory=list)
    details: dict[tuple[FixSource, int], tuple[float, float, float]] = field(default_factory=dict)
    current: list[tuple[int, np.ndarray]] = field(default_factory=list)
    rod_tip: dict[int, np.ndarray] = field(default_factory=dict)
    solver_ok: dict[int, bool] = field(default_factory=dict)
    rpm_feedback: dict[int, np.ndarray] = field(default_factory=dict)
    metadata: dict[str, str] = field(default_factory=dict)
    warnings: Counter = field(default_factory=Counter)
    not_replayed: dict[str, str] = field(default_factory=dict)  # topic -> type

    @property
    def grid(self) -> dict[str, dict[str, float]]:
        """The control grid per phase the log was flown on ({} if not said)."""
        return json.loads(self.metadata.get("grid", "{}"))


def _navigation(message, kind: str) -> np.ndarray:
    nav = np.full(NAVIGATION.size, np.nan)
    if kind == "nav_msgs/msg/Odometry":
        nav[NAVIGATION.eta] = m.eta_of(message.pose.pose)
        nav[NAVIGATION.nu] = m.nu_of(message.twist.twist)
    else:  # a pose without velocities: the controller gets NaN velocities
        pose = message.pose.pose if kind.endswith("WithCovarianceStamped") else message.pose
        nav[NAVIGATION.eta] = m.eta_of(pose)
    return nav


def _fix(message, kind: str, ns: int, source: FixSource, earth_frame: str) -> RecordedFix:
    if kind == "geometry_msgs/msg/PoseStamped":
        pose, cov = message.pose, None
    else:
        pose, cov = message.pose.pose, message.pose.covariance
    eta = m.eta_of(pose)
    sigma = np.full(3, np.nan)
    if cov is not None and len(cov) == 36 and any(cov[7 * i] > 0 for i in range(3)):
        sigma = np.sqrt(np.array([cov[0], cov[7], cov[14]], dtype=float))
    return RecordedFix(
        ns, m.stamp_ns(message), source, eta[:3], float(eta[5]), sigma,
        absolute=message.header.frame_id == earth_frame,
    )  # fmt: skip


def read_inputs(path: Path | str, topic_map: TopicMap | None = None) -> Inputs:
    """The replay inputs of the MCAP log at `path` through `topic_map` (default: the
    toolkit's own topics)."""
    require_mcap()
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader
    from mcap_ros2.decoder import DecoderFactory

    path = Path(path)
    topic_map = topic_map or TopicMap()
    kind_of = {t: k for k, topics in topic_map.inputs().items() for t in topics}
    inputs = Inputs()
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    decoders: dict[int, object] = {}
    factory = DecoderFactory()
    last: dict[int, int] = {}
    seen: set[tuple[int, int, bytes]] = set()
    try:
        stream = path.open("rb")
    except OSError as exc:
        raise UserError(f"{path}: cannot read the log ({exc.strerror})") from None
    with stream:
        try:
            records = StreamReader(stream, validate_crcs=True).records
            for record in records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Metadata) and record.name == METADATA:
                    inputs.metadata = dict(record.metadata)
                elif isinstance(record, Message):
                    _take(record, channels, schemas, decoders, factory, kind_of, topic_map,
                          inputs, last, seen)  # fmt: skip
        except (McapError, struct.error, ValueError, EOFError, OSError) as exc:
            why = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
            inputs.warnings[f"truncated or corrupt after the last whole record ({why})"] += 1
    if not channels and not inputs.navigation:
        why = "not MCAP, or cut before its first message" if inputs.warnings else "empty"
        raise UserError(f"{path}: not an MCAP log with any channel ({why})")
    present = {c.topic: schemas[c.schema_id].name if c.schema_id in schemas else "?"
               for c in channels.values()}  # fmt: skip
    for kind, topics in topic_map.inputs().items():
        for topic in topics:
            if topic not in present:
                inputs.warnings[f"{kind}: topic {topic} is not in the log"] += 1
    if not inputs.navigation:
        raise UserError(
            f"{path}: no navigation to replay (topics {list(topic_map.navigation)}); "
            "map the log's own navigation topic with --topics"
        )
    inputs.not_replayed = {t: k for t, k in present.items() if t not in kind_of}
    inputs.navigation.sort(key=lambda item: item[0])
    inputs.fixes.sort(key=lambda fix: fix.ns)
    inputs.current.sort(key=lambda item: item[0])
    return inputs


def _take(record, channels, schemas, decoders, factory, kind_of, topic_map, inputs, last, seen):
    """Decode one message record into `inputs` (or count why not)."""
    channel = channels.get(record.channel_id)
    if channel is None:
        inputs.warnings["messages on an undeclared channel (dropped)"] += 1
        return
    kind = kind_of.get(channel.topic)
    if kind is None:
        return
    schema = schemas.get(channel.schema_id)
    type_name = schema.name if schema is not None else "(no schema)"
    expected = topic_map.types.get(channel.topic)
    if type_name not in READABLE[kind] or (expected and expected != type_name):
        allowed = [expected] if expected else list(READABLE[kind])
        raise UserError(
            f"topic {channel.topic}: type {type_name} cannot be read as {kind}; "
            f"expected one of {allowed}"
        )
    key = (record.channel_id, record.log_time, bytes(record.data))
    if key in seen:
        inputs.warnings[f"{channel.topic}: duplicated messages (dropped)"] += 1
        return
    seen.add(key)
    if record.log_time < last.get(record.channel_id, -1):
        inputs.warnings[f"{channel.topic}: messages out of order (replayed in time order)"] += 1
    last[record.channel_id] = max(record.log_time, last.get(record.channel_id, -1))
    decoder = decoders.get(channel.schema_id)
    if decoder is None:
        decoder = decoders[channel.schema_id] = factory.decoder_for(
            channel.message_encoding, schema
        )
        if decoder is None:
            encoding = f"{channel.message_encoding} / {schema.encoding if schema else 'none'}"
            raise UserError(
                f"topic {channel.topic}: encoding {encoding} cannot be decoded; expected "
                "cdr messages with a ros2msg schema (ROS 2)"
            )
    ns = record.log_time
    try:
        message = decoder(record.data)
        if kind == "navigation":
            inputs.navigation.append((ns, _navigation(message, type_name)))
        elif kind in ("usbl", "camera"):
            source = FixSource.USBL if kind == "usbl" else FixSource.OPTICAL
            inputs.fixes.append(_fix(message, type_name, ns, source, topic_map.earth_frame))
        elif kind in ("usbl_detail", "camera_detail"):
            source = FixSource.USBL if kind == "usbl_detail" else FixSource.OPTICAL
            delivered, measured, confidence = (float(v) for v in message.data[:3])
            inputs.details[(source, ns)] = (delivered, measured, confidence)
        elif kind == "current":
            v = message.vector
            inputs.current.append((ns, np.array([v.x, v.y, v.z], dtype=float)))
        elif kind == "rod_tip":
            p = message.point
            inputs.rod_tip[ns] = np.array([p.x, p.y, p.z], dtype=float)
        elif kind == "rpm_feedback":
            inputs.rpm_feedback[ns] = np.array(message.data, dtype=float)
        elif kind == "diagnostics":
            values = {kv.key: kv.value for s in message.status for kv in s.values}
            inputs.solver_ok[ns] = values.get("ok", "true") == "true"
    except Exception:
        inputs.warnings[f"{channel.topic}: messages missing a field or malformed (dropped)"] += 1
