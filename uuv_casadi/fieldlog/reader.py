"""A recorded log's replay inputs, read and checked: navigation, USBL and camera fixes,
DVL current, rod tip and controller status, each in time order, with what was wrong.

The file (a regular file only) is read record by record, by each record's stated length,
so a truncated log gives what it holds up to the cut and a damaged record or chunk costs
only itself. What reading may cost is bounded before any byte is decompressed: a chunk
declaring more than `MAX_CHUNK_BYTES` decompressed, or more than `MAX_EXPANSION` times its
compressed bytes, or past the log's budget (`decompression_budget`: at most
`MAX_EXPANSION` times the file's size, `MAX_DECOMPRESSED_BYTES` in all) is skipped and
counted, and a chunk is never decompressed past its declared size; no record over
`MAX_RECORD_BYTES` is held, attachments are never read. Every problem is counted in
`Inputs.warnings` (one line per kind, however often it happened) or, when the replay
cannot run, raised as a one-line `UserError`: a mapped topic the log lacks, a type that
cannot be read as its input, messages out of order (replayed in time order), duplicates
(dropped), messages missing a field or with values out of range (dropped), a corrupt
chunk (skipped), a recorded control grid out of range (the scenario's used), a truncated
file.
"""

from __future__ import annotations

import io
import json
import math
import struct
import zlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from uuv_casadi.errors import UserError, one_line
from uuv_casadi.fieldlog import messages as m
from uuv_casadi.fieldlog.recorder import METADATA, require_mcap
from uuv_casadi.fieldlog.topics import OPTIONAL, READABLE, TopicMap
from uuv_casadi.formulation.phase import MAX_HORIZON, Phase
from uuv_casadi.guidance.pose_filter import FixSource
from uuv_casadi.model.layout import NAVIGATION
from uuv_casadi.safe_files import open_regular_file

MiB = 1 << 20
#: Largest decompressed size a chunk may declare [bytes] (MCAP writers cut chunks of 1-8 MiB).
MAX_CHUNK_BYTES = 64 * MiB
#: Largest record held in memory [bytes]: a chunk of `MAX_CHUNK_BYTES`, stored uncompressed.
MAX_RECORD_BYTES = MAX_CHUNK_BYTES + MiB
#: Largest ratio of a chunk's declared decompressed size to its compressed bytes (LZ4
#: cannot exceed 255; the toolkit's chunks reach 4-5; zstd beyond this is a crafted bomb).
MAX_EXPANSION = 1024
#: Most bytes decompressed from one log, whatever its size [bytes].
MAX_DECOMPRESSED_BYTES = 16 * 1024 * MiB
#: A recorded control period must lie in a scenario phase's range [s] (formulation/phase.py).
GRID_DT_S = (1e-3, 10.0)
#: Largest magnitude of a fix's logged times and a logged value [s, m, N] (as the inputs').
MAX_VALUE = 1e12

_MAGIC = b"\x89MCAP0\r\n"
_OPCODES = {"header": 0x01, "footer": 0x02, "schema": 0x03, "channel": 0x04, "message": 0x05,
            "chunk": 0x06, "metadata": 0x0C, "data_end": 0x0F}  # fmt: skip
_EXAMPLE_CHARS = 80


def decompression_budget(file_bytes: int) -> int:
    """Most bytes the reader decompresses from a log of `file_bytes` [bytes]."""
    return min(MAX_DECOMPRESSED_BYTES, MAX_EXPANSION * max(file_bytes, 1))


class Warnings(Mapping[str, int]):
    """Problems counted per kind: one line per kind however often it happened, naming its
    first example (a topic, a reason) and how many others like it there were.

    A kind is a template with one ``{}`` for the example; as a mapping it is line -> count
    (``"/uuv/navigation: duplicated messages (dropped)": 3``)."""

    def __init__(self) -> None:
        self._counts: dict[str, int] = {}
        self._examples: dict[str, dict[str, None]] = {}

    def add(self, kind: str, example: object = "", count: int = 1) -> None:
        """Count `count` occurrences of `kind` with `example` (its first one is kept)."""
        self._counts[kind] = self._counts.get(kind, 0) + count
        self._examples.setdefault(kind, {})[one_line(example, _EXAMPLE_CHARS)] = None

    def copy(self) -> Warnings:
        other = Warnings()
        other._counts = dict(self._counts)
        other._examples = {k: dict(v) for k, v in self._examples.items()}
        return other

    def _line(self, kind: str) -> str:
        examples = self._examples[kind]
        first = next(iter(examples))
        text = kind.format(first) if "{}" in kind else kind
        return text if len(examples) == 1 else f"{text} (and {len(examples) - 1} more like it)"

    def __getitem__(self, line: str) -> int:
        for kind, count in self._counts.items():
            if self._line(kind) == line:
                return count
        raise KeyError(line)

    def __iter__(self) -> Iterator[str]:
        return (self._line(kind) for kind in self._counts)

    def __len__(self) -> int:
        return len(self._counts)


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
    """Per input, (log time [ns], value) in time order; `warnings` counts each problem;
    `grid`: the control grid per phase the log was flown on, as checked ({} if not said or
    not usable: the scenario's phases are used)."""

    navigation: list[tuple[int, np.ndarray]] = field(default_factory=list)
    fixes: list[RecordedFix] = field(default_factory=list)
    details: dict[tuple[FixSource, int], tuple[float, float, float]] = field(default_factory=dict)
    current: list[tuple[int, np.ndarray]] = field(default_factory=list)
    rod_tip: dict[int, np.ndarray] = field(default_factory=dict)
    solver_ok: dict[int, bool] = field(default_factory=dict)
    rpm_feedback: dict[int, np.ndarray] = field(default_factory=dict)
    ship_estimate: list[tuple[int, np.ndarray]] = field(default_factory=list)  # stamp, xyz [m]
    metadata: dict[str, str] = field(default_factory=dict)
    warnings: Warnings = field(default_factory=Warnings)
    not_replayed: dict[str, str] = field(default_factory=dict)  # topic -> type
    grid: dict[str, dict[str, Any]] = field(default_factory=dict)  # phase -> {dt [s], horizon}


def check_grid(text: str) -> dict[str, dict[str, Any]]:
    """The `grid` metadata (JSON: phase -> {dt [s], horizon [steps]}) checked before it
    drives the replay's loop: known phases, dt in `GRID_DT_S`, an integer horizon in
    1..`MAX_HORIZON`. Raises `ValueError` naming what is wrong."""
    try:
        data = json.loads(text)
    except (ValueError, RecursionError):
        raise ValueError("not JSON") from None
    if not isinstance(data, dict):
        raise ValueError("expected a mapping of phases")
    phases = [p.value for p in Phase]
    grid = {}
    for name, spec in data.items():
        if name not in phases:
            raise ValueError(f"unknown phase {one_line(name, 40)!r}; expected one of {phases}")
        if not isinstance(spec, dict) or not {"dt", "horizon"} <= set(spec):
            raise ValueError(f"{name}: expected {{dt, horizon}}")
        dt, horizon = spec["dt"], spec["horizon"]
        lo, hi = GRID_DT_S
        if not _is_number(dt) or not lo <= dt <= hi:
            raise ValueError(f"{name}: expected {lo:g} <= dt <= {hi:g} s, got {_short(dt)}")
        if not _is_number(horizon) or horizon != int(horizon) or not 1 <= horizon <= MAX_HORIZON:
            raise ValueError(
                f"{name}: expected an integer 1 <= horizon <= {MAX_HORIZON}, got {_short(horizon)}"
            )
        grid[name] = {"dt": float(dt), "horizon": int(horizon)}
    return grid


def _is_number(value: object) -> bool:
    """A finite JSON number (an integer too large for a float is not)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:
        return False


def _short(value: object) -> str:
    return one_line(repr(value), 40)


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
    if cov is not None and len(cov) == 36:
        variance = np.array([cov[0], cov[7], cov[14]], dtype=float)
        if np.isfinite(variance).all() and (variance >= 0).all() and (variance > 0).any():
            sigma = np.sqrt(variance)  # else not stated: the scenario's sensor noise
    return RecordedFix(
        ns, m.stamp_ns(message), source, eta[:3], float(eta[5]), sigma,
        absolute=message.header.frame_id == earth_frame,
    )  # fmt: skip


def read_inputs(path: Path | str, topic_map: TopicMap | None = None) -> Inputs:
    """The replay inputs of the MCAP log at `path` through `topic_map` (default: the
    toolkit's own topics)."""
    require_mcap()
    path = Path(path)
    topic_map = topic_map or TopicMap()
    kind_of = {t: k for k, topics in topic_map.inputs().items() for t in topics}
    inputs = Inputs()
    state = _State(kind_of, topic_map, inputs)
    stream, size = open_regular_file(path)
    with stream:
        if stream.read(len(_MAGIC)) != _MAGIC:
            raise UserError(f"{path}: not an MCAP log (no MCAP magic at its start)")
        _read_records(_Records(stream, size), state)
    channels, schemas = state.channels, state.schemas
    if not channels and not inputs.navigation:
        why = "cut before its first channel" if inputs.warnings else "empty"
        raise UserError(f"{path}: not an MCAP log with any channel ({why})")
    present = {c.topic: schemas[c.schema_id].name if c.schema_id in schemas else "?"
               for c in channels.values()}  # fmt: skip
    for kind, topics in topic_map.inputs().items():
        for topic in topics:
            if topic not in present and kind not in OPTIONAL:
                inputs.warnings.add(f"{kind}: topic {{}} is not in the log", topic)
    if not inputs.navigation:
        shown = one_line(list(topic_map.navigation), 80)
        raise UserError(
            f"{path}: no navigation to replay (topics {shown}); "
            "map the log's own navigation topic with --topics"
        )
    if "grid" in inputs.metadata:
        try:
            inputs.grid = check_grid(inputs.metadata["grid"])
        except ValueError as exc:
            inputs.warnings.add("metadata grid: {} (the scenario's phases used)", exc)
    inputs.not_replayed = {t: k for t, k in present.items() if t not in kind_of}
    inputs.navigation.sort(key=lambda item: item[0])
    inputs.fixes.sort(key=lambda fix: fix.ns)
    inputs.current.sort(key=lambda item: item[0])
    return inputs


class _Corrupt(Exception):
    """A record or chunk that cannot be read (the reason is its message)."""


@dataclass
class _State:
    """What reading a log keeps between records."""

    kind_of: dict[str, str]
    topic_map: TopicMap
    inputs: Inputs
    schemas: dict[int, Any] = field(default_factory=dict)
    channels: dict[int, Any] = field(default_factory=dict)
    decoders: dict[int, Any] = field(default_factory=dict)
    last: dict[int, int] = field(default_factory=dict)
    seen: set[tuple[int, int, int]] = field(default_factory=set)
    decompressed: int = 0


class _Records:
    """The log's records as (opcode, body), read by their stated lengths: a record past the
    file's end stops the reading, one too large to hold is skipped unread."""

    def __init__(self, stream: BinaryIO, size: int) -> None:
        self.stream, self.size, self.at = stream, size, len(_MAGIC)
        self.budget = decompression_budget(size)

    def __iter__(self) -> Iterator[tuple[int, bytes | None]]:
        """(opcode, body or None when skipped)."""
        while True:
            head = self.stream.read(9)
            if len(head) < 9:
                if head or self.at < self.size:
                    raise _Corrupt("cut inside a record's header")
                raise _Corrupt("ends without a footer")
            opcode, length = struct.unpack("<BQ", head)
            self.at += 9
            if length > self.size - self.at:
                raise _Corrupt(f"a record of {length} bytes runs past the file's end")
            wanted = opcode in _OPCODES.values()
            if not wanted or length > MAX_RECORD_BYTES:
                self.stream.seek(length, io.SEEK_CUR)
                self.at += length
                yield opcode, None
                continue
            body = self.stream.read(length)
            self.at += len(body)
            if len(body) < length:
                raise _Corrupt("cut inside a record")
            yield opcode, body


def _read_records(records: _Records, state: _State) -> None:
    """Every record of the data section into `state` (each failure counted)."""
    warnings = state.inputs.warnings
    try:
        for opcode, body in records:
            if opcode in (_OPCODES["data_end"], _OPCODES["footer"]):
                return  # the summary section repeats what the data section said
            if body is None:
                if opcode in _OPCODES.values():
                    warnings.add("records larger than {} bytes (skipped)", MAX_RECORD_BYTES)
                continue
            try:
                if opcode == _OPCODES["chunk"]:
                    _read_chunk(body, records.budget, state)
                else:
                    _read_record(opcode, body, state)
            except _Corrupt as exc:
                warnings.add("corrupt records or chunks (skipped; first: {})", exc)
    except _Corrupt as exc:
        warnings.add("truncated or corrupt after the last whole record ({})", exc)


def _read_record(opcode: int, body: bytes | memoryview, state: _State) -> None:
    """One record outside a chunk, or inside one (schemas, channels, messages)."""
    from mcap.data_stream import ReadDataStream
    from mcap.records import Channel, Metadata, Schema

    if opcode == _OPCODES["message"]:
        if len(body) < 22:
            raise _Corrupt("a message record shorter than its header")
        channel_id, _, log_time, _ = struct.unpack_from("<HIQQ", body)
        _take(channel_id, log_time, body[22:], state)
        return
    kinds = {_OPCODES["schema"]: Schema, _OPCODES["channel"]: Channel,
             _OPCODES["metadata"]: Metadata}  # fmt: skip
    kind = kinds.get(opcode)
    if kind is None:
        return  # the header, or a record a chunk may not hold
    try:
        record = kind.read(ReadDataStream(io.BytesIO(body)))
    except Exception as exc:  # the mcap library's reads raise anything on damaged bytes
        raise _Corrupt(
            f"a malformed {kind.__name__.lower()} record ({type(exc).__name__})"
        ) from None
    if isinstance(record, Schema):
        state.schemas[record.id] = record
        for channel_id, channel in state.channels.items():
            if channel.schema_id == record.id:
                state.decoders.pop(channel_id, None)
    elif isinstance(record, Channel):
        state.channels[record.id] = record
        state.decoders.pop(record.id, None)
    elif record.name == METADATA:
        state.inputs.metadata.update(record.metadata)


def _read_chunk(body: bytes, budget: int, state: _State) -> None:
    """A chunk's records, decompressed within its declared size and the log's budget."""
    from mcap.data_stream import ReadDataStream
    from mcap.records import Chunk

    try:
        chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
    except Exception as exc:
        raise _Corrupt(f"a malformed chunk record ({type(exc).__name__})") from None
    declared, packed = chunk.uncompressed_size, len(chunk.data)
    if declared > MAX_CHUNK_BYTES:
        raise _Corrupt(
            f"a chunk declares {declared} bytes decompressed (at most {MAX_CHUNK_BYTES})"
        )
    if chunk.compression and declared > MAX_EXPANSION * max(packed, 1):
        raise _Corrupt(
            f"a chunk declares {declared} bytes from {packed} (at most {MAX_EXPANSION}x)"
        )
    if state.decompressed + declared > budget:
        raise _Corrupt(f"chunks beyond the log's budget of {budget} bytes decompressed")
    state.decompressed += declared
    data = _decompress(chunk.compression, chunk.data, declared)
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise _Corrupt("a chunk's CRC does not match its content")
    view, at = memoryview(data), 0
    while at < len(data):
        if len(data) - at < 9:
            raise _Corrupt("a chunk cut inside a record's header")
        opcode, length = struct.unpack_from("<BQ", data, at)
        at += 9
        if length > len(data) - at:
            raise _Corrupt("a record runs past its chunk's end")
        _read_record(opcode, view[at : at + length], state)
        at += length


def _decompress(compression: str, data: bytes, declared: int) -> bytes:
    """`data` decompressed to exactly `declared` bytes, never more held (else `_Corrupt`)."""
    if compression == "":
        out = data
    elif compression == "lz4":
        import lz4.frame

        decompressor = lz4.frame.LZ4FrameDecompressor()
        try:
            out = decompressor.decompress(data, max_length=declared + 1)
        except RuntimeError as exc:
            raise _Corrupt(f"an LZ4 chunk does not decompress ({exc})") from None
        if len(out) == declared and not decompressor.eof:
            raise _Corrupt("an LZ4 chunk holds more than it declares, or is cut")
    elif compression == "zstd":
        import zstandard

        reader = zstandard.ZstdDecompressor(max_window_size=MAX_CHUNK_BYTES).stream_reader(
            io.BytesIO(data), read_across_frames=True
        )
        parts, total = [], 0
        try:
            while total <= declared:
                part = reader.read(declared + 1 - total)
                if not part:
                    break
                parts.append(part)
                total += len(part)
        except zstandard.ZstdError as exc:
            raise _Corrupt(f"a zstd chunk does not decompress ({exc})") from None
        out = b"".join(parts)
    else:
        raise _Corrupt(f"a chunk in an unknown compression {compression!r}")
    if len(out) != declared:
        raise _Corrupt(f"a chunk decompresses to {len(out)} bytes, not the {declared} it declares")
    return out


def _take(channel_id: int, log_time: int, data: bytes | memoryview, state: _State) -> None:
    """Decode one message into `state.inputs` (or count why not)."""
    inputs, warnings = state.inputs, state.inputs.warnings
    channel = state.channels.get(channel_id)
    if channel is None:
        warnings.add("messages on an undeclared channel (dropped; first: channel {})", channel_id)
        return
    kind = state.kind_of.get(channel.topic)
    if kind is None:
        return
    topic = one_line(channel.topic, _EXAMPLE_CHARS)
    schema = state.schemas.get(channel.schema_id)
    type_name = schema.name if schema is not None else "(no schema)"
    expected = state.topic_map.types.get(channel.topic)
    if type_name not in READABLE[kind] or (expected and expected != type_name):
        allowed = [expected] if expected else list(READABLE[kind])
        raise UserError(
            f"topic {topic}: type {one_line(type_name, 60)} cannot be read as {kind}; "
            f"expected one of {allowed}"
        )
    data = bytes(data)
    key = (channel_id, log_time, hash(data))
    if key in state.seen:
        warnings.add("{}: duplicated messages (dropped)", topic)
        return
    state.seen.add(key)
    if log_time < state.last.get(channel_id, -1):
        warnings.add("{}: messages out of order (replayed in time order)", topic)
    state.last[channel_id] = max(log_time, state.last.get(channel_id, -1))
    decoder = _decoder(channel, schema, state)
    if decoder is None:
        warnings.add("{}: its schema cannot be parsed (messages dropped)", topic)
        return
    try:
        message = decoder(data)
        _store(kind, message, type_name, log_time, inputs, state.topic_map.earth_frame)
    except _OutOfRange as exc:
        warnings.add("{}", f"{topic}: {exc} (dropped)")
    except Exception:  # the CDR decoder raises anything on damaged bytes; a field missing
        warnings.add("{}: messages missing a field or malformed (dropped)", topic)


class _OutOfRange(ValueError):
    """A decoded message whose values the replay cannot use (the reason is its message)."""


def _decoder(channel, schema, state: _State):
    """The channel's CDR decoder, made once; None if its schema cannot be parsed. An
    encoding other than ROS 2's is one line."""
    if channel.id in state.decoders:
        return state.decoders[channel.id]
    if channel.message_encoding != "cdr" or schema is None or schema.encoding != "ros2msg":
        encoding = f"{channel.message_encoding} / {schema.encoding if schema else 'none'}"
        raise UserError(
            f"topic {one_line(channel.topic, _EXAMPLE_CHARS)}: encoding {one_line(encoding, 60)} "
            "cannot be decoded; expected cdr messages with a ros2msg schema (ROS 2)"
        )
    from mcap_ros2.decoder import DecoderFactory

    try:  # a factory per channel: it keeps decoders by schema id, which a log may reuse
        decoder = DecoderFactory().decoder_for(channel.message_encoding, schema)
    except Exception:  # a damaged schema text: the parser raises anything
        decoder = None
    state.decoders[channel.id] = decoder
    return decoder


def _finite(values: np.ndarray, what: str, limit: float = MAX_VALUE) -> np.ndarray:
    if not (np.isfinite(values).all() and (np.abs(values) <= limit).all()):
        raise _OutOfRange(f"{what} not finite or beyond {limit:g}")
    return values


def _store(kind: str, message, type_name: str, ns: int, inputs: Inputs, earth: str) -> None:
    """A decoded message as its input, its values checked where the replay needs them so."""
    if kind == "navigation":
        inputs.navigation.append((ns, _navigation(message, type_name)))
    elif kind in ("usbl", "camera"):
        source = FixSource.USBL if kind == "usbl" else FixSource.OPTICAL
        inputs.fixes.append(_fix(message, type_name, ns, source, earth))
    elif kind in ("usbl_detail", "camera_detail"):
        source = FixSource.USBL if kind == "usbl_detail" else FixSource.OPTICAL
        delivered, measured, confidence = _finite(
            np.array(message.data[:3], dtype=float), "fix detail times"
        ).tolist()
        if not 0.0 <= confidence <= 1.0:
            raise _OutOfRange(f"fix detail confidence {confidence:g} outside [0, 1]")
        inputs.details[(source, ns)] = (delivered, measured, confidence)
    elif kind == "current":
        v = message.vector
        inputs.current.append((ns, _finite(np.array([v.x, v.y, v.z], dtype=float), "current")))
    elif kind == "rod_tip":
        p = message.point
        inputs.rod_tip[ns] = np.array([p.x, p.y, p.z], dtype=float)
    elif kind == "rpm_feedback":
        inputs.rpm_feedback[ns] = _finite(np.array(message.data, dtype=float), "rpm feedback")
    elif kind == "ship_estimate":  # the run's own estimate, at the filter's time (stamp)
        position = _finite(m.eta_of(message.pose.pose)[:3], "ship estimate")
        inputs.ship_estimate.append((m.stamp_ns(message), position))
    elif kind == "diagnostics":
        values = {kv.key: kv.value for s in message.status for kv in s.values}
        inputs.solver_ok[ns] = values.get("ok", "true").strip() == "true"  # padded or not
