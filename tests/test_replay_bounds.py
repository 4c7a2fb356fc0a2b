"""`uuv-casadi replay` bounded on crafted and damaged logs (issue 37): a recorded grid
out of range, a chunk declaring a huge size, a zstd bomb, a flipped bit in an LZ4 chunk, a
navigation gap, topic maps that are not regular files or not of the right shape, a huge
topic map, NaN in a fix's detail, rpm feedback of the wrong size. Each is a counted
warning (one line per kind) or one line and exit 2, within a time limit and a memory cap,
never an internal error or a hang."""

from __future__ import annotations

import math
import os
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mcap_ros2", reason="needs the [mcap] extra")

from tests.config_fuzz import time_limit as deadline
from tests.replay_logs import chunk_fields, chunk_with, records, rewrite, short_log, with_grid
from uuv_casadi.cli import main
from uuv_casadi.errors import UserError
from uuv_casadi.fieldlog import topics as tp
from uuv_casadi.fieldlog.reader import MAX_CHUNK_BYTES, Warnings, read_inputs
from uuv_casadi.fieldlog.replay import MAX_NAVIGATION_GAP_S, replay
from uuv_casadi.fieldlog.topics import MAX_MAPPED_TOPICS, load_topic_map
from uuv_casadi.scenario import load_scenario
from uuv_casadi.simulation.registry import build_controller

MEMORY_CAP = 1 << 30  # address space of a CLI run under test [bytes]


@pytest.fixture(scope="session")
def short(tmp_path_factory):
    return short_log(tmp_path_factory)


@pytest.fixture(scope="session")
def short_scenario(short):
    return load_scenario(short[1])


@pytest.fixture(scope="session")
def logs(short, tmp_path_factory) -> dict[str, Path]:
    """The short log in chunks of 16 KB: LZ4, zstd, uncompressed."""
    folder = tmp_path_factory.mktemp("replay-bounds")
    return {
        c: rewrite(short[0], folder / f"{c}.mcap", compression=c) for c in ("lz4", "zstd", "none")
    }


_MEASURED = (  # VmHWM: this program's peak (ru_maxrss keeps the forking parent's across exec)
    "import re, sys\n"
    "from pathlib import Path\n"
    "from uuv_casadi.cli import main\n"
    "code = main(sys.argv[1:])\n"
    "hwm = re.search(r'VmHWM:\\s+(\\d+) kB', Path('/proc/self/status').read_text())[1]\n"
    "print(f'maxrss_kb {hwm}', file=sys.stderr)\n"
    "sys.exit(code)\n"
)


def cli(args: list[str], timeout: float = 60) -> tuple[int, list[str], int]:
    """The CLI in a process capped at `MEMORY_CAP` of address space: exit code, its
    stderr's lines (without the measurement) and its peak resident memory [bytes]."""

    def cap():
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, MEMORY_CAP))

    done = subprocess.run(
        [sys.executable, "-c", _MEASURED, *args],
        capture_output=True, text=True, timeout=timeout, preexec_fn=cap,
        env={**os.environ, "UUV_CASADI_DEBUG": ""},
    )  # fmt: skip
    lines = done.stderr.splitlines()
    peak = [int(line.split()[1]) * 1024 for line in lines if line.startswith("maxrss_kb ")]
    return done.returncode, [x for x in lines if not x.startswith("maxrss_kb ")], max(peak or [0])


def _replay_args(log: Path, config: Path, out: Path, *extra: str) -> list[str]:
    return ["replay", str(log), "--config", str(config), "--out", str(out), *extra]


# ---- the recorded grid: checked before it drives the loop


@pytest.mark.parametrize(
    "grid, said",
    [
        ({"long": {"dt": 0, "horizon": 1}}, "expected 0.001 <= dt <= 10 s, got 0"),
        ({"long": {"dt": -0.1, "horizon": 1}}, "got -0.1"),
        ({"long": {"dt": 1e-300, "horizon": 1}}, "got 1e-300"),
        ({"long": {"dt": 1e300, "horizon": 1}}, "got 1e+300"),
        ('{"long": {"dt": NaN, "horizon": 1}}', "got nan"),
        ({"long": {"dt": 0.1, "horizon": 1_000_000}}, "horizon <= 300, got 1000000"),
        ({"long": {"dt": 0.1, "horizon": 2.5}}, "got 2.5"),
        ({"long": {"dt": 0.1, "horizon": True}}, "got True"),
        ({"long": {"dt": 0.1, "horizon": 10**400}}, "horizon"),
        ({"long": {"dt": "0.1", "horizon": 1}}, "got '0.1'"),
        ({"long": {"dt": 0.1}}, "expected {dt, horizon}"),
        ({"long": [0.1, 1]}, "expected {dt, horizon}"),
        ({"bogus": {"dt": 0.1, "horizon": 1}}, "unknown phase 'bogus'"),
        ([1, 2], "expected a mapping of phases"),
        ("{not json", "not JSON"),
        ("[" * 100_000, "not JSON"),
        ({"long": {"dt": 0.07, "horizon": 1}}, "not a whole multiple of the sensor tick"),
    ],
)
def test_a_recorded_grid_out_of_range_is_one_warning_and_the_scenarios_grid(
    grid, said, logs, short_scenario, tmp_path
):
    log = tmp_path / "grid.mcap"
    log.write_bytes(with_grid(logs["lz4"].read_bytes(), grid))
    with deadline(30):
        result = replay(read_inputs(log), short_scenario)
    (line,) = [w for w in result.warnings if w.startswith("metadata grid:")]
    assert said in line and line.endswith("(the scenario's phases used)")
    dt = short_scenario.mpc.phases[min(short_scenario.mpc.phases)].dt
    assert len(result.rows) <= 6.0 / dt + 2  # the log's 6 s on the scenario's grid


def test_a_zero_period_grid_through_the_command_line_is_bounded(logs, short, tmp_path):
    """dt = 0 looped without end with memory growing; now one warning, exit 0."""
    log = tmp_path / "dt0.mcap"
    log.write_bytes(with_grid(logs["lz4"].read_bytes(), {"long": {"dt": 0, "horizon": 1}}))
    code, err, peak = cli(_replay_args(log, short[1], tmp_path / "out"))
    assert code == 0, err
    assert [e for e in err if e.startswith("warning: metadata grid")] and peak < 600e6


# ---- the log's chunks: sizes checked before decompressing


def test_a_chunk_declaring_a_huge_size_is_skipped_before_decompressing(logs, tmp_path):
    data = bytearray(logs["zstd"].read_bytes())
    clean = len(read_inputs(logs["zstd"]).navigation)
    chunk = chunk_with(logs["zstd"], tp.NAVIGATION)
    at = chunk_fields(bytes(data), chunk)["uncompressed_size"]
    data[at : at + 8] = (2**64 - 1).to_bytes(8, "little")
    log = tmp_path / "huge.mcap"
    log.write_bytes(data)
    inputs = read_inputs(log)
    (line,) = [w for w in inputs.warnings if "declares 18446744073709551615 bytes" in w]
    assert f"at most {MAX_CHUNK_BYTES}" in line
    assert 0.8 * clean < len(inputs.navigation) < clean  # that chunk only


def _zstd_bomb(size: int) -> bytes:
    """A zstd frame of `size` zero bytes (its header says so), a few KB."""
    import io

    import zstandard

    sink = io.BytesIO()
    with zstandard.ZstdCompressor(level=3).stream_writer(sink, size=size, closefd=False) as w:
        block = bytes(1 << 20)
        for _ in range(size >> 20):
            w.write(block)
    return sink.getvalue()


def _with_chunk_data(data: bytes, index: int, payload: bytes, declared: int) -> bytes:
    """`data` with chunk `index`'s compressed bytes replaced by `payload` declaring
    `declared` bytes decompressed (record and data lengths fixed, CRC left unchecked)."""
    import struct

    chunk = [r for r in records(data) if r.opcode == 0x06][index]
    f = chunk_fields(data, chunk)
    body = bytearray(data[chunk.body : f["data_length"]])
    rel = f["uncompressed_size"] - chunk.body
    body[rel : rel + 12] = struct.pack("<QI", declared, 0)
    body += struct.pack("<Q", len(payload)) + payload
    record = struct.pack("<BQ", 0x06, len(body)) + bytes(body)
    return data[: chunk.start] + record + data[chunk.body + chunk.length :]


@pytest.mark.parametrize("declares", ["its own size", "the bomb's size"])
def test_a_zstd_bomb_is_refused_within_a_memory_cap(declares, logs, short, tmp_path):
    """A 1 GiB zstd frame of a few KB in a chunk: the library's decompress allocated what
    the frame says (the 39 KB log at 2.1 GB); now decompressed to at most the chunk's
    declared size, itself at most 64 MiB and 1024x its compressed bytes."""
    data = logs["zstd"].read_bytes()
    bomb = _zstd_bomb(1 << 30)
    chunk = [r for r in records(data) if r.opcode == 0x06][1]
    own = int.from_bytes(data[chunk_fields(data, chunk)["uncompressed_size"] :][:8], "little")
    declared = own if declares == "its own size" else 1 << 30
    log = tmp_path / "bomb.mcap"
    log.write_bytes(_with_chunk_data(data, 1, bomb, declared))
    assert log.stat().st_size < 200_000  # a 1 GiB frame in ~33 KB
    code, err, peak = cli(_replay_args(log, short[1], tmp_path / "out"))
    assert code == 0 and not any("internal error" in e for e in err), err
    assert any("corrupt records or chunks" in e for e in err)
    assert peak < 400e6


@pytest.mark.parametrize("where", [4, 7, 12, "middle", "last"])
def test_a_flipped_bit_in_an_lz4_chunk_costs_that_chunk_alone(where, logs):
    """The frame's flags, block size, first block byte, middle, checksum: the chunk is
    skipped and counted, the chunks after it still read (they all stopped there, or the
    LZ4 error was an internal error)."""
    data = bytearray(logs["lz4"].read_bytes())
    clean = len(read_inputs(logs["lz4"]).navigation)
    chunk = chunk_with(logs["lz4"], tp.NAVIGATION)
    f = chunk_fields(bytes(data), chunk)
    offset = {"middle": f["size"] // 2, "last": f["size"] - 1}.get(where, where)
    data[f["data"] + offset] ^= 0x10
    log = logs["lz4"].with_name(f"flip-{where}.mcap")
    log.write_bytes(data)
    inputs = read_inputs(log)
    assert any(w.startswith("corrupt records or chunks") for w in inputs.warnings)
    assert 0.8 * clean < len(inputs.navigation) < clean


def test_a_log_that_is_not_a_regular_file_is_one_line(tmp_path):
    fifo = tmp_path / "log.mcap"
    os.mkfifo(fifo)
    for path in (fifo, Path("/dev/zero"), tmp_path):
        with deadline(10), pytest.raises(UserError, match="is not a regular file"):
            read_inputs(path)


# ---- time: the replayed span


def test_a_gap_in_navigation_ends_the_replay_there(short, short_scenario, tmp_path):
    """The last navigation message a million seconds later: it looped for 10^7 decisions;
    now the replay ends at the gap, said once."""
    late = 10**15  # ns

    def shifted(topic: str, ns: int) -> int:
        return ns + late if topic == tp.NAVIGATION and ns >= 5_000_000_000 else ns

    log = rewrite(short[0], tmp_path / "gap.mcap", log_time=shifted)
    with deadline(30):
        result = replay(read_inputs(log), short_scenario)
    (line,) = [w for w in result.warnings if w.startswith("navigation stops at")]
    assert "1e+06 s" in line and result.rows[-1]["t"] < 5.0 + MAX_NAVIGATION_GAP_S


# ---- topic maps


@pytest.mark.parametrize("kind", ["fifo", "/dev/zero", "folder"])
def test_a_topic_map_that_is_not_a_regular_file_is_one_line(kind, tmp_path):
    path = {"fifo": tmp_path / "map.yaml", "/dev/zero": Path("/dev/zero"), "folder": tmp_path}[kind]
    if kind == "fifo":
        os.mkfifo(path)
    with deadline(10), pytest.raises(UserError, match=r"expected a regular file|cannot read"):
        load_topic_map(path)


@pytest.mark.parametrize(
    "text, said",
    [
        (b"1: /a\nnavigation: /b\n", "unknown key 1"),
        (b"navigation: [[/a]]\n", "navigation[0]: expected a topic name"),
        (b"navigation: {topic: [/a]}\n", "navigation: expected {topic: NAME"),
        (b"navigation: {topic: /a, rate: 5}\n", "navigation: expected {topic: NAME"),
        (b"usbl: [{topic: /u, type: [x]}]\n", "usbl[0]: expected {topic: NAME"),
        (b"navigation: [/a, 3]\n", "navigation[1]: expected a topic name"),
        (b"navigation: ''\n", "navigation: expected a topic name"),
        (b"earth_frame: [x]\n", "earth_frame: expected a frame name"),
        (b"navigation: /\xff\xfe\n", "expected UTF-8 text"),
        (b"navigation: /a\nnavigation: /b\n", "duplicate key"),
        (b"a: &x [1]\nb: *x\n", ""),
        (b"- 1\n- 2\n", "expected a mapping"),
        (b"{" * 200 + b"}" * 200, ""),
    ],
)
def test_a_malformed_topic_map_is_one_line(text, said, tmp_path):
    path = tmp_path / "map.yaml"
    path.write_bytes(text)
    with pytest.raises(UserError) as error:
        load_topic_map(path)
    message = str(error.value)
    assert str(path) in message and said in message and "\n" not in message


def test_a_huge_topic_map_says_each_kind_of_warning_once(logs, short, tmp_path, capsys):
    """5,000 mapped topics the log lacks: it printed a line for each; now one line per
    input, with the count and the first topic. Past `MAX_MAPPED_TOPICS`: one line, exit 2."""
    topics = [f"/missing/{i}" for i in range(5000)]
    path = tmp_path / "map.yaml"
    path.write_text("navigation: [/uuv/navigation, " + ", ".join(topics) + "]\n")
    assert main(_replay_args(logs["lz4"], short[1], tmp_path / "out", "--topics", str(path))) == 0
    err = capsys.readouterr().err.splitlines()
    (line,) = [e for e in err if "/missing/" in e]
    assert "navigation: topic /missing/0 is not in the log (and 4999 more like it)" in line
    assert line.endswith("(5000x)") and len(err) < 15
    many = [f"/m/{i}" for i in range(MAX_MAPPED_TOPICS + 1)]
    path.write_text("navigation: [" + ", ".join(many) + "]\n")
    assert main(_replay_args(logs["lz4"], short[1], tmp_path / "out", "--topics", str(path))) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert f"at most {MAX_MAPPED_TOPICS} topics" in line


def test_warnings_are_one_line_per_kind_with_a_count_and_the_first_example():
    warnings = Warnings()
    for i in range(100_000):
        warnings.add("{}: duplicated messages (dropped)", f"/t/{i % 1000}")
    warnings.add("{}: duplicated messages (dropped)", "x" * 10_000)
    warnings.add("one kind without an example")
    assert dict(warnings) == {
        "/t/0: duplicated messages (dropped) (and 1000 more like it)": 100_001,
        "one kind without an example": 1,
    }


# ---- values the replay cannot use


def test_nan_in_a_fix_detail_drops_that_detail_and_says_so(short, short_scenario, tmp_path):
    def nan(message: dict) -> dict:
        message["data"][1] = math.nan
        return message

    clean = replay(read_inputs(short[0]), short_scenario)
    log = rewrite(short[0], tmp_path / "nan.mcap", edit={tp.USBL_DETAIL: nan})
    result = replay(read_inputs(log), short_scenario)
    said = f"{tp.USBL_DETAIL}: fix detail times not finite or beyond 1e+12 (dropped)"
    assert result.warnings[said] == sum(f["source"] == "usbl" for f in clean.fixes) > 0
    assert len(result.fixes) == len(clean.fixes)  # each fix still replayed, on its stamps


def test_rpm_feedback_of_the_wrong_size_is_not_given_to_the_controller(
    short, short_scenario, tmp_path
):
    def short_feedback(message: dict) -> dict:
        message["data"] = message["data"][:3]
        return message

    log = rewrite(short[0], tmp_path / "rpm.mcap", edit={tp.FEEDBACK: short_feedback})
    controller = build_controller(short_scenario, "pid")
    lags = []
    step = controller.step

    def recording(measurement, reference):
        lags.append(measurement.lag)
        return step(measurement, reference)

    controller.step = recording
    try:
        result = replay(read_inputs(log), short_scenario, controller)
        good = replay(read_inputs(short[0]), short_scenario, controller)
    finally:
        controller.close()
    said = "rpm feedback of 3 values, expected 10 (the controller's estimate used)"
    assert result.warnings[said] == len(result.rows) - 1
    steps = len(result.rows) - 1
    assert all(lag is None for lag in lags[:steps])
    assert all(lag is not None and lag.shape == (10,) for lag in lags[steps + 1 :])
    assert good.warnings.get(said) is None and np.isfinite(lags[-1]).all()
