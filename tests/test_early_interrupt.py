"""Ctrl-C at any moment of `uuv-casadi run` leaves a finished run.mcap: a real run process
is sent SIGINT as a terminal sends it (to its process group) the moment its output folder
appears, while its controller builds, at its first step and a few steps in; each time it
exits 130 with its timeseries, events, metrics and a log that both the mcap library and
the project's reader read whole (summary and footer, every schema and channel, the
metadata), holding the steps that were flown (zero included). A killed run (SIGKILL) still
leaves a finished log: the writer finishes the file when its input ends. A link planted as
run.mcap is not written through."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from uuv_casadi.errors import UserError
from uuv_casadi.fieldlog import topics as tp
from uuv_casadi.fieldlog.reader import read_inputs
from uuv_casadi.fieldlog.writer import METADATA

from .conftest import scenario_variant

pytest.importorskip("mcap_ros2", reason="needs the [mcap] extra")

from mcap.reader import make_reader
from mcap.records import Channel, Metadata, Schema
from mcap.stream_reader import StreamReader

MAGIC = b"\x89MCAP0\r\n"
#: The real CLI, its controller build wrapped: with MODE=build it says so (touches MARK)
#: and waits there; with MODE=step, at step AT it copies run.mcap as it is on disk to
#: SNAPSHOT (if set), touches MARK and waits there (steps 1..AT-1 flown).
WRAPPER = """
import os, shutil, sys, time
from pathlib import Path
import uuv_casadi.reporting as reporting
from uuv_casadi.cli import main

mark, mode, at = Path(os.environ["MARK"]), os.environ["MODE"], int(os.environ.get("AT", 0))
real = reporting.build_controller

def build(scenario, kind, *args, **kwargs):
    if mode == "build":
        mark.touch()
        time.sleep(120)
    controller = real(scenario, kind, *args, **kwargs)
    step, calls = controller.step, [0]

    def stepping(*a, **k):
        calls[0] += 1
        if calls[0] == at:
            if "SNAPSHOT" in os.environ:
                shutil.copy(os.environ["LOG"], os.environ["SNAPSHOT"])
            mark.touch()
            time.sleep(120)
        return step(*a, **k)

    controller.step = stepping
    return controller

reporting.build_controller = build
sys.exit(main(sys.argv[1:]))
"""


def _short(data: dict, controller: str = "pid") -> None:
    data["simulation"]["duration_s"] = 8.0
    data["simulation"]["plant_execution"] = "casadi"  # nothing to compile for the plant
    data["controllers"]["default"] = controller


@pytest.fixture(scope="module")
def config(tmp_path_factory) -> Path:
    return scenario_variant(tmp_path_factory.mktemp("early"), _short)


def _interrupt(
    tmp_path: Path,
    config: Path,
    wait_for: str,
    at: int = 0,
    sig: int = signal.SIGINT,
    snapshot: Path | None = None,
) -> tuple[subprocess.CompletedProcess, Path]:
    """Start `uuv-casadi run` in its own process group and send `sig` to the group the
    moment `wait_for` happens: "folder" (the output folder appears), "build" (the
    controller build begins) or "step" (step `at` begins; run.mcap copied to `snapshot`
    then, if given)."""
    out, mark = tmp_path / "out", tmp_path / "mark"
    env = {
        **os.environ, "MARK": str(mark), "MODE": wait_for, "AT": str(at),
        "LOG": str(out / "run.mcap"),
    }  # fmt: skip
    if snapshot is not None:
        env["SNAPSHOT"] = str(snapshot)
    command = [sys.executable, "-c", WRAPPER, "run", str(config), "--out", str(out), "--quiet"]
    proc = subprocess.Popen(
        command, env=env, start_new_session=True,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    seen = out if wait_for == "folder" else mark
    deadline = time.monotonic() + 120
    while not seen.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the run never reached the moment"
        time.sleep(0.001)
    os.killpg(proc.pid, sig)
    stdout, stderr = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr), out


def _log(path: Path, controller: str = "pid") -> int:
    """Check `path` is a finished log with every schema, channel and the metadata; the
    control steps in it (its diagnostics messages)."""
    data = path.read_bytes()
    assert data[:8] == MAGIC and data[-8:] == MAGIC, "no footer: the file is not finished"
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        assert {s.name for s in summary.schemas.values()} == set(tp.TYPES.values())
        assert {c.topic for c in summary.channels.values()} == set(tp.TYPES)
        metadata = [dict(r.metadata) for r in reader.iter_metadata() if r.name == METADATA]
        assert metadata and metadata[-1]["controller"] == controller
        assert "grid" in metadata[-1]
        counts = summary.statistics.channel_message_counts
        by_topic = {c.topic: counts.get(i, 0) for i, c in summary.channels.items()}
        steps = by_topic[tp.DIAGNOSTICS]
        assert sum(1 for _ in reader.iter_messages()) == summary.statistics.message_count
    try:
        inputs = read_inputs(path)
    except UserError as exc:  # a run cut before t = 0 has no navigation to replay
        assert steps == 0 and "no navigation" in str(exc), exc
    else:
        assert not inputs.warnings, inputs.warnings
        assert len(inputs.solver_ok) == steps
    return steps


def _files_of_an_interrupted_run(
    proc: subprocess.CompletedProcess, out: Path, controller: str = "pid"
) -> int:
    """Exit 130, the run's files, no word of an incomplete log; the steps flown."""
    assert proc.returncode == 130, proc.stderr
    assert "Traceback" not in proc.stderr and "incomplete" not in proc.stderr, proc.stderr
    for name in ("timeseries.csv", "events.json", "metrics.json", "run.mcap"):
        assert (out / name).is_file(), name
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["failure_cause"] == "interrupted"
    rows = list(csv.DictReader((out / "timeseries.csv").open()))
    steps = _log(out / "run.mcap", controller)
    assert steps == len(rows) == metrics["steps"]
    return steps


def test_ctrl_c_as_the_output_folder_appears_leaves_a_finished_log(config, tmp_path):
    proc, out = _interrupt(tmp_path, config, "folder")
    _files_of_an_interrupted_run(proc, out)


def test_ctrl_c_while_the_controller_builds_leaves_a_finished_log(config, tmp_path):
    proc, out = _interrupt(tmp_path, config, "build")
    assert _files_of_an_interrupted_run(proc, out) == 0


def test_the_log_is_begun_before_the_first_step(config, tmp_path):
    """At step 1 the file on disk already holds its header, every schema and channel and
    the metadata (read linearly, as a reader of a cut file would); Ctrl-C there."""
    proc, out = _interrupt(tmp_path, config, "step", at=1, snapshot=tmp_path / "begun.mcap")
    assert _files_of_an_interrupted_run(proc, out) == 0
    records = []
    with (tmp_path / "begun.mcap").open("rb") as f:
        try:
            records.extend(StreamReader(f).records)
        except Exception:  # the unfinished file's end
            pass
    schemas = {r.name for r in records if isinstance(r, Schema)}
    channels = {r.topic for r in records if isinstance(r, Channel)}
    metadata = [r for r in records if isinstance(r, Metadata) and r.name == METADATA]
    assert schemas == set(tp.TYPES.values()) and channels == set(tp.TYPES)
    assert metadata and metadata[0].metadata["seed"] == "0"


def test_ctrl_c_a_few_steps_in_keeps_those_steps(config, tmp_path):
    proc, out = _interrupt(tmp_path, config, "step", at=6)
    assert _files_of_an_interrupted_run(proc, out) == 5


def test_a_killed_run_still_leaves_a_finished_log(config, tmp_path):
    """SIGKILL to the run's group a few steps in: the run writes nothing more, but its
    writer (its own process group) finishes run.mcap when its input ends."""
    proc, out = _interrupt(tmp_path, config, "step", at=6, sig=signal.SIGKILL)
    assert proc.returncode == -signal.SIGKILL
    deadline = time.monotonic() + 30
    log = out / "run.mcap"
    while log.read_bytes()[-8:] != MAGIC:  # the writer finishing on its own
        assert time.monotonic() < deadline, "the writer never finished the log"
        time.sleep(0.05)
    assert _log(log) >= 0


@pytest.mark.slow
def test_ctrl_c_early_in_a_sil_run_leaves_a_finished_log(tmp_path):
    """`--controller sil`: Ctrl-C reaches the C runtime's process too. The paper's phases,
    so the `uuv_sil` program is the one tests/test_sil.py builds (one compile a session)."""
    config = scenario_variant(tmp_path, lambda d: _short(d, "sil"))
    proc, out = _interrupt(tmp_path, config, "step", at=3)
    assert _files_of_an_interrupted_run(proc, out, "sil") == 2


def test_a_link_planted_as_run_mcap_is_not_written_through(config, tmp_path, capsys):
    """The writer opens run.mcap refusing links: the file outside stays as it was, the
    run stands, and its log is said to be incomplete in one line."""
    from uuv_casadi.reporting import run_to_dir
    from uuv_casadi.scenario import load_scenario

    outside = tmp_path / "outside.txt"
    outside.write_text("keep me\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / "run.mcap").symlink_to(outside)
    _, metrics = run_to_dir(load_scenario(config), "pid", out, progress=False, plots=False)
    assert outside.read_text() == "keep me\n"
    assert "symbolic link" in metrics["mcap_error"], metrics["mcap_error"]
    said = capsys.readouterr().err.strip().splitlines()
    assert [line for line in said if "run.mcap is incomplete" in line], said
