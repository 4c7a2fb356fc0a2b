"""A fuzz of `uuv-casadi replay`'s inputs (issue 37): a real run's log truncated, bit
flipped, its records' and chunks' size fields rewritten, its grid metadata replaced by
random JSON, and random topic maps, each case run through the command line in a process
capped at `MEMORY_CAP` of address space with a deadline per case. Every case must end in
exit 0 (warnings) or exit 2 (one line), never an internal error, a hang or the cap.

The cases come from fixed seeds, so a failure names a case that reproduces:
`_cases(seed)` rebuilds it."""

from __future__ import annotations

import json
import os
import random
import struct
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mcap_ros2", reason="needs the [mcap] extra")

from tests.replay_logs import chunk_fields, records, rewrite, short_log, with_grid

pytestmark = pytest.mark.slow

MEMORY_CAP = 1 << 30  # address space of the process that runs the cases [bytes]
CASE_DEADLINE_S = 20.0  # wall time of one case (a clean replay takes ~0.7 s)
PEAK_BOUND = 700e6  # peak resident memory over every case [bytes]
CASES_PER_KIND = 8
KINDS = ("truncate", "flip", "record_length", "chunk_field", "grid", "topic_map")
SEEDS = range(2)  # one process each: the cases of a seed run in one process


def _random_json(rng: random.Random, depth: int = 0):
    """A random JSON value: numbers at the edges, strings, lists, nested mappings."""
    atoms = [0, -1, 1, 0.1, 1e-300, 1e300, 2**64, -(2**63), True, None, "", "0.1", "long",
             float("nan"), float("inf"), "é"]  # fmt: skip
    if depth > 3 or rng.random() < 0.4:
        return rng.choice(atoms)
    if rng.random() < 0.5:
        return [_random_json(rng, depth + 1) for _ in range(rng.randint(0, 4))]
    keys = ["long", "short", "dt", "horizon", "bogus", ""]
    return {rng.choice(keys): _random_json(rng, depth + 1) for _ in range(rng.randint(0, 4))}


def _topic_map_text(rng: random.Random) -> bytes:
    roles = ["navigation", "usbl", "camera", "rpm", "current", "bogus"]
    choice = rng.randrange(5)
    if choice == 0:
        return bytes(rng.randrange(256) for _ in range(rng.randint(0, 400)))
    if choice == 1:
        mapping = {rng.choice(roles): _random_json(rng) for _ in range(rng.randint(0, 6))}
        return json.dumps(mapping, allow_nan=True).encode()
    if choice == 2:
        return "".join(
            f"{rng.choice(roles)}: /t{i}\n" for i in range(rng.randint(1, 3000))
        ).encode()
    if choice == 3:
        return b"navigation: [" * rng.randint(1, 2000)
    return f"{rng.choice(roles)}: {{a: {{b: [1, 2, {{c: d}}]}}}}\n".encode()


def _cases(seed: int, logs: dict[str, bytes]) -> list[tuple[str, bytes, bytes | None]]:
    """(name, log bytes, topic-map bytes or None) of the cases of `seed`."""
    rng = random.Random(seed)
    out = []
    for kind in KINDS:
        for i in range(CASES_PER_KIND):
            compression = ("lz4", "zstd", "none")[i % 3]
            data = bytearray(logs[compression])
            topics = None
            chunks = [r for r in records(bytes(data)) if r.opcode == 0x06]
            if kind == "truncate":
                data = data[: rng.randrange(len(data))]
            elif kind == "flip":
                for _ in range(rng.choice([1, 1, 3, 20])):
                    data[rng.randrange(8, len(data))] ^= 1 << rng.randrange(8)
            elif kind == "record_length":
                record = rng.choice(records(bytes(data)))
                value = rng.choice([0, 1, 8, 2**31, 2**63, 2**64 - 1, rng.randrange(1 << 40)])
                struct.pack_into("<Q", data, record.start + 1, value)
            elif kind == "chunk_field":
                fields = chunk_fields(bytes(data), rng.choice(chunks))
                name = rng.choice(["uncompressed_size", "uncompressed_crc", "data_length"])
                width = 4 if name == "uncompressed_crc" else 8
                value = rng.choice([0, 1, 2**32 - 1, 2**63, 2**64 - 1, rng.randrange(1 << 30)])
                data[fields[name] : fields[name] + width] = (value % (1 << 8 * width)).to_bytes(
                    width, "little"
                )
            elif kind == "grid":
                grid = _random_json(rng)
                if rng.random() < 0.6:  # a mapping of phases, its values at the edges
                    grid = {p: {"dt": _random_json(rng, 4), "horizon": _random_json(rng, 4)}
                            for p in rng.sample(["long", "short", "bogus"], 2)}  # fmt: skip
                text = json.dumps(grid) if rng.random() < 0.8 else json.dumps(grid)[:-1]
                data = bytearray(with_grid(bytes(data), text))
            else:
                topics = _topic_map_text(rng)
            out.append((f"seed {seed} {kind} {i} ({compression})", bytes(data), topics))
    return out


_DRIVER = """
import contextlib, io, json, re, signal, sys
from uuv_casadi.cli import main

def expire(*_):
    raise TimeoutError("deadline")

signal.signal(signal.SIGALRM, expire)
results = []
for name, log, topics, config, out in json.loads(sys.stdin.read()):
    args = ["replay", log, "--config", config, "--out", out, "--quiet"]  # no stage lines
    if topics:
        args += ["--topics", topics]
    err = io.StringIO()
    signal.setitimer(signal.ITIMER_REAL, float(sys.argv[1]))
    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
            code = main(args)
    except BaseException as e:
        code = f"raised {type(e).__name__}: {e}"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
    status = open("/proc/self/status").read()  # VmHWM: ru_maxrss keeps the parent's
    peak = int(re.search(r"VmHWM:\\s+(\\d+) kB", status)[1]) * 1024
    results.append([name, code, err.getvalue().splitlines(), peak])
print(json.dumps(results))
"""


@pytest.fixture(scope="module")
def clean_logs(tmp_path_factory) -> tuple[dict[str, bytes], Path]:
    log, config = short_log(tmp_path_factory)
    folder = tmp_path_factory.mktemp("replay-fuzz-clean")
    return {
        c: rewrite(log, folder / f"{c}.mcap", compression=c).read_bytes()
        for c in ("lz4", "zstd", "none")
    }, config


@pytest.mark.parametrize("seed", SEEDS)
def test_replay_fuzz_no_hang_no_internal_error_memory_bounded(seed, clean_logs, tmp_path):
    logs, config = clean_logs
    jobs = []
    for n, (name, data, topics) in enumerate(_cases(seed, logs)):
        log = tmp_path / f"case{n}.mcap"
        log.write_bytes(data)
        topic_file = None
        if topics is not None:
            topic_file = tmp_path / f"case{n}.topics.yaml"
            topic_file.write_bytes(topics)
        jobs.append([name, str(log), topic_file and str(topic_file), str(config),
                     str(tmp_path / f"out{n}")])  # fmt: skip

    def cap():
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, MEMORY_CAP))

    done = subprocess.run(
        [sys.executable, "-c", _DRIVER, str(CASE_DEADLINE_S)],
        input=json.dumps(jobs), capture_output=True, text=True, preexec_fn=cap,
        timeout=CASE_DEADLINE_S * len(jobs), env={**os.environ, "UUV_CASADI_DEBUG": ""},
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    results = json.loads(done.stdout.splitlines()[-1])
    assert len(results) == len(jobs)
    bad = [
        f"{name}: {code} {err[-1:] if err else ''}"
        for name, code, err, _ in results
        if code not in (0, 2) or any("internal error" in line for line in err)
    ]
    assert not bad, "\n".join(bad)
    refused = [err for _, code, err, _ in results if code == 2]
    assert all(len(err) == 1 and err[0].startswith("uuv-casadi: error: ") for err in refused), (
        refused
    )
    assert max(peak for *_, peak in results) < PEAK_BOUND
    # The fuzz reaches both answers: some cases refused in one line, some replayed.
    codes = [code for _, code, _, _ in results]
    assert codes.count(0) and codes.count(2)
