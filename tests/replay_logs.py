"""Logs for the replay's bound and fuzz tests: a short real run's log (made once per
session), the same messages rewritten in other chunkings and compressions, and the byte
layout of its records, so a test can damage one field of one record."""

from __future__ import annotations

import json
import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

MAGIC = b"\x89MCAP0\r\n"
CHUNK, METADATA = 0x06, 0x0C
PAPER = Path(__file__).resolve().parents[1] / "configs" / "paper_docking.yaml"
DURATION_S = 6.0  # long enough for USBL fixes, details, current and rpm feedback


def short_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(run.mcap of a 6 s PID run of the paper scenario, that scenario's file), made once
    per session (the base temporary folder is the session's)."""
    from uuv_casadi.cli import main

    folder = tmp_path_factory.getbasetemp() / "replay-short-log"
    log, config = folder / "run" / "run.mcap", folder / "short.yaml"
    if not log.is_file():
        folder.mkdir(exist_ok=True)
        config.write_text(f"base: {PAPER}\nsimulation: {{duration_s: {DURATION_S}}}\n")
        main(["run", str(config), "--controller", "pid", "--quiet", "--out", str(log.parent)])
        assert log.is_file()
    return log, config


def rewrite(
    source: Path,
    target: Path,
    *,
    compression: str = "lz4",
    chunk_size: int = 16 * 1024,
    metadata: dict[str, str] | None = None,
    edit: dict[str, Callable[[dict], dict]] | None = None,
    log_time: Callable[[str, int], int] | None = None,
) -> Path:
    """`source`'s schemas, channels and messages written again into `target` with the mcap
    library: chunks of about `chunk_size` bytes in `compression` ("lz4", "zstd", "none"),
    its `uuv_casadi` metadata updated by `metadata`, each message of a topic in `edit`
    decoded, passed through its function (a message as a dict) and encoded again, and its
    log time [ns] `log_time(topic, ns)` if given."""
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    with source.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        meta = {}
        for record in reader.iter_metadata():
            if record.name == "uuv_casadi":
                meta.update(record.metadata)
        messages = list(reader.iter_messages(log_time_order=False))
    meta.update(metadata or {})
    kinds = {"lz4": CompressionType.LZ4, "zstd": CompressionType.ZSTD,
             "none": CompressionType.NONE}  # fmt: skip
    with target.open("wb") as f:
        writer = Writer(f, chunk_size=chunk_size, compression=kinds[compression])
        writer.start(profile="ros2", library="test")
        schema_ids = {
            s.id: writer.register_schema(s.name, s.encoding, s.data)
            for s in summary.schemas.values()
        }
        channel_ids = {
            c.id: writer.register_channel(c.topic, c.message_encoding, schema_ids[c.schema_id])
            for c in summary.channels.values()
        }
        for schema, channel, message in messages:
            data = message.data
            if edit and channel.topic in edit:
                data = _edited(schema, data, edit[channel.topic])
            ns = message.log_time if log_time is None else log_time(channel.topic, message.log_time)
            writer.add_message(channel_ids[channel.id], ns, data, ns)
        writer.add_metadata("uuv_casadi", meta)
        writer.finish()
    return target


def _edited(schema, data: bytes, function: Callable[[dict], dict]) -> bytes:
    from mcap_ros2._dynamic import serialize_dynamic
    from mcap_ros2.decoder import DecoderFactory

    decoded = DecoderFactory().decoder_for("cdr", schema)(data)
    encode = serialize_dynamic(schema.name, schema.data.decode())[schema.name]
    return bytes(encode(function(_plain(decoded))))


def _plain(value):
    """A decoded ROS 2 message as dicts and lists (what the encoder takes)."""
    if hasattr(value, "__slots__"):
        return {name: _plain(getattr(value, name)) for name in value.__slots__}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


@dataclass(frozen=True)
class Record:
    """One record of a log's data section: opcode, where it starts and its body's span."""

    opcode: int
    start: int
    body: int
    length: int


def records(data: bytes) -> list[Record]:
    """The records of `data` (a whole MCAP file) up to its data end."""
    out, at = [], len(MAGIC)
    while at + 9 <= len(data):
        opcode, length = struct.unpack_from("<BQ", data, at)
        out.append(Record(opcode, at, at + 9, length))
        if opcode == 0x0F:
            break
        at += 9 + length
    return out


def chunk_fields(data: bytes, record: Record) -> dict[str, int]:
    """Offsets in `data` of a chunk record's fields: uncompressed_size, uncompressed_crc,
    compression, data_length, data (and the data's length)."""
    at = record.body + 16
    (compression_length,) = struct.unpack_from("<I", data, at + 12)
    data_at = at + 16 + compression_length
    (data_length,) = struct.unpack_from("<Q", data, data_at)
    return {"uncompressed_size": at, "uncompressed_crc": at + 8, "compression": at + 16,
            "data_length": data_at, "data": data_at + 8, "size": data_length}  # fmt: skip


def metadata_record(name: str, values: dict[str, str]) -> bytes:
    """A metadata record's bytes (opcode, length, body)."""

    def text(s: str) -> bytes:
        raw = s.encode()
        return struct.pack("<I", len(raw)) + raw

    pairs = b"".join(text(k) + text(v) for k, v in values.items())
    body = text(name) + struct.pack("<I", len(pairs)) + pairs
    return struct.pack("<BQ", METADATA, len(body)) + body


def with_grid(data: bytes, grid: object) -> bytes:
    """`data` with a `uuv_casadi` metadata record whose grid is `grid` (JSON, or the text
    itself if a string) inserted before its data end: the last said, it is the one read."""
    text = grid if isinstance(grid, str) else json.dumps(grid)
    end = records(data)[-1]
    assert end.opcode == 0x0F
    return data[: end.start] + metadata_record("uuv_casadi", {"grid": text}) + data[end.start :]


def chunk_with(path: Path, topic: str) -> Record:
    """The middle one of the chunk records of the log at `path` that hold `topic`."""
    from mcap.reader import make_reader

    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    (channel,) = [i for i, c in summary.channels.items() if c.topic == topic]
    starts = [c.chunk_start_offset for c in summary.chunk_indexes
              if channel in c.message_index_offsets]  # fmt: skip
    by_start = {r.start: r for r in records(path.read_bytes())}
    return by_start[starts[len(starts) // 2]]
