"""A log's stamps from a real epoch (`--start-time`) and diagnostics values as plain texts
(issue 36): the first stamp of a run's log is the given epoch, read by the mcap reader and by
rosbags; the replay of such a log is the replay of the same run stamped from 0, its
replay.mcap on the original's clock; /diagnostics values carry no padding, and a log whose
values are padded (as logs before 2026-12-25 had them) still replays."""

from __future__ import annotations

import calendar
import dataclasses
import re
from pathlib import Path

import pytest

from tests.conftest import scenario_variant, short_paper_scenario
from tests.test_fieldlog import _nav, _write_log
from uuv_casadi.cli import main
from uuv_casadi.errors import UserError
from uuv_casadi.fieldlog import messages as m
from uuv_casadi.fieldlog import topics as tp
from uuv_casadi.fieldlog.reader import read_inputs
from uuv_casadi.fieldlog.replay import replay
from uuv_casadi.reporting import run_to_dir

pytest.importorskip("mcap_ros2", reason="needs the [mcap] extra")

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

#: 2026-12-25T09:30:00.25Z, from the calendar alone (no datetime parsing).
EPOCH_NS = calendar.timegm((2026, 12, 25, 9, 30, 0)) * 1_000_000_000 + 250_000_000
DURATION_S = 8.0  # simulated: a few control steps of each kind, fixes included


@pytest.mark.parametrize(
    "text, expected",
    [
        ("2026-12-25T09:30:00.25Z", EPOCH_NS),
        ("2026-12-25T10:30:00.250+01:00", EPOCH_NS),
        ("2026-12-25T04:30:00.25-05:00", EPOCH_NS),
        (str(EPOCH_NS // 10**9) + ".25", EPOCH_NS),
        (" 1798191000.123456789 ", 1798191000 * 10**9 + 123456789),  # to the nanosecond
        ("0", 0),
    ],
)
def test_a_start_time_is_read_to_its_nanosecond(text, expected):
    assert m.start_time_ns(text, 1200.0) == expected


@pytest.mark.parametrize(
    "text, said",
    [
        ("2026-12-25T09:30:00", "has no zone; append Z"),
        ("tomorrow", "expected an ISO 8601 time with its zone"),
        ("nan", "expected an ISO 8601 time"),
        ("inf", "expected an ISO 8601 time"),
        ("-1", "outside 1970-01-01T00:00:00Z"),
        ("1e999999999", "outside"),  # refused before it is scaled: no huge integer
        ("2038-01-19T02:54:08Z", "less the run's 1200 s"),  # its last stamp past 2^31 - 1
    ],
)
def test_a_bad_start_time_is_one_line(text, said):
    with pytest.raises(UserError) as caught:
        m.start_time_ns(text, 1200.0)
    assert said in str(caught.value) and "\n" not in str(caught.value)
    assert str(caught.value).startswith("--start-time: ")


def test_the_last_start_a_run_fits_is_accepted():
    last = 2**31 - 1 - 1200
    assert m.start_time_ns(str(last), 1200.0) == last * 10**9


def test_the_cli_refuses_a_bad_start_time_in_one_line_before_writing(tmp_path, capsys):
    out = tmp_path / "run"
    code = main([
        "run", "configs/paper_docking.yaml", "--controller", "pid", "--out", str(out),
        "--start-time", "2026-12-25 09:30",
    ])  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert code == 2 and "--start-time" in err and len(err.splitlines()) == 1
    assert not out.exists()


def _short(duration_s: float = DURATION_S):
    scenario = short_paper_scenario()
    sim = dataclasses.replace(scenario.settings.simulation, duration_s=duration_s)
    return dataclasses.replace(
        scenario, settings=dataclasses.replace(scenario.settings, simulation=sim)
    )


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """The short scenario flown by the PID twice: stamped from 0 and from EPOCH_NS."""
    scenario = _short()
    base = tmp_path_factory.mktemp("epoch")
    out = {}
    for name, start in (("zero", 0), ("epoch", EPOCH_NS)):
        run_to_dir(scenario, "pid", base / name, progress=False, plots=False, start_ns=start)
        out[name] = base / name / "run.mcap"
    return scenario, out


def _decoded(path: Path):
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        metadata = {r.name: r.metadata for r in reader.iter_metadata()}
        messages = [
            (c.topic, msg.log_time, ros) for _, c, msg, ros in reader.iter_decoded_messages()
        ]
    return metadata, messages


def _stamps(ros) -> list[int]:
    """Every header stamp of a decoded message [ns] (transforms' and paths' too)."""
    found = []
    if hasattr(ros, "header"):
        found.append(m.stamp_ns(ros))
    for name in ("transforms", "poses", "markers"):
        for part in getattr(ros, name, ()):
            found.extend(_stamps(part))
    if hasattr(ros, "clock"):
        found.append(ros.clock.sec * 10**9 + ros.clock.nanosec)
    return found


def test_the_logs_first_stamp_is_the_epoch_for_the_mcap_reader(logs):
    _, paths = logs
    meta0, zero = _decoded(paths["zero"])
    meta1, epoch = _decoded(paths["epoch"])
    assert meta1["uuv_casadi"]["start_time"] == "2026-12-25T09:30:00.250000000Z"
    assert "start_time" not in meta0["uuv_casadi"]  # the default: as before
    assert min(ns for _, ns, _ in epoch) == EPOCH_NS
    assert min(ns for _, ns, _ in zero) == 0
    assert len(zero) == len(epoch) > 100
    for (topic0, ns0, ros0), (topic1, ns1, ros1) in zip(zero, epoch, strict=True):
        assert topic0 == topic1 and ns1 - ns0 == EPOCH_NS
        stamps0, stamps1 = _stamps(ros0), _stamps(ros1)
        if topic0 == "/scene/markers":  # the bodies frame-locked at stamp 0 (the latest
            bodies = [k for k, one in enumerate(ros0.markers) if one.ns != "predicted"]
            for k in bodies:  # transform of their frame); the predicted line moves
                assert stamps0[k] == stamps1[k] == 0
            stamps0 = [s for k, s in enumerate(stamps0) if k not in bodies]
            stamps1 = [s for k, s in enumerate(stamps1) if k not in bodies]
        assert [s + EPOCH_NS for s in stamps0] == stamps1, topic0
    first = next(ros for topic, _, ros in epoch if topic == tp.NAVIGATION)
    assert m.stamp_ns(first) == EPOCH_NS
    clock = next(ros for topic, _, ros in epoch if topic == "/clock").clock
    assert (clock.sec, clock.nanosec) == (EPOCH_NS // 10**9, 250_000_000)


def _rosbags(path: Path):
    """(topic, log time, message) of every message, decoded by rosbags from the schemas the
    log carries (rosbags' own CDR reader and message parser)."""
    typesys = pytest.importorskip("rosbags.typesys", reason="needs rosbags")
    store = typesys.get_typestore(typesys.Stores.EMPTY)
    separator = re.compile(r"^=+\s*$", re.M)
    with path.open("rb") as f:
        reader = make_reader(f)
        for schema in reader.get_summary().schemas.values():
            first, *others = separator.split(schema.data.decode())
            types = typesys.get_types_from_msg(first, schema.name)
            for part in others:
                head, _, body = part.strip().partition("\n")
                types.update(typesys.get_types_from_msg(body, head.removeprefix("MSG: ")))
            store.register(types)
        return [
            (c.topic, msg.log_time, store.deserialize_cdr(msg.data, s.name))
            for s, c, msg in reader.iter_messages(log_time_order=True)
        ]


def test_rosbags_reads_the_epoch_and_diagnostics_without_padding(logs):
    """rosbags: the first message and the first navigation stamped at the epoch; every
    /controller/diagnostics value a plain text (no surrounding blanks), each number one
    that Python reads, the solve time the run's to its 6 significant digits."""
    _, paths = logs
    decoded = _rosbags(paths["epoch"])
    assert decoded[0][1] == EPOCH_NS
    navigation = next(msg for topic, _, msg in decoded if topic == tp.NAVIGATION)
    assert navigation.header.stamp.sec * 10**9 + navigation.header.stamp.nanosec == EPOCH_NS
    diagnostics = [msg for topic, _, msg in decoded if topic == tp.DIAGNOSTICS]
    assert len(diagnostics) > 10
    for message in diagnostics:
        values = {kv.key: kv.value for kv in message.status[0].values}
        assert set(values) == {"ok", "solve_ms", "qp_iterations", "slack", "residual",
                               "phase", "stage"}  # fmt: skip
        for key, value in values.items():
            assert value == value.strip() and value, (key, value)
        for key in ("solve_ms", "qp_iterations", "slack", "residual"):
            float(values[key])
        assert values["ok"] in ("true", "false")


def test_the_replay_of_an_epoch_log_is_the_replay_from_zero_on_its_clock(logs, tmp_path):
    scenario, paths = logs
    zero, epoch = (replay(read_inputs(paths[k]), scenario) for k in ("zero", "epoch"))
    assert epoch.start_ns == EPOCH_NS and zero.start_ns == 0
    assert len(zero.rows) == len(epoch.rows) > 5
    for a, b in zip(zero.rows, epoch.rows, strict=True):
        assert a.keys() == b.keys()
        for key in a:
            same = a[key] == b[key] or (a[key] != a[key] and b[key] != b[key])  # NaN
            assert same, key
    assert zero.estimator == epoch.estimator and zero.fixes == epoch.fixes
    out = tmp_path / "replay"
    code = main([
        "replay", str(paths["epoch"]), "--config", str(scenario_variant(tmp_path, lambda d: d)),
        "--out", str(out), "--quiet",
    ])  # fmt: skip
    assert code == 0
    _, replayed = _decoded(out / "replay.mcap")
    assert min(ns for _, ns, _ in replayed) >= EPOCH_NS
    estimate = next(ros for t, _, ros in replayed if t == "/replay/mothership/estimate")
    assert m.stamp_ns(estimate) >= EPOCH_NS


def _diagnostics(ns: int, ok: bool, width: int) -> tuple[str, str, int, dict]:
    pad = (lambda text: f"{text:>{width}}") if width else (lambda text: text)
    values = {"ok": str(ok).lower(), "solve_ms": pad("0.0812"), "qp_iterations": pad("3"),
              "slack": pad("0"), "residual": pad("1.2e-09"), "phase": "long",
              "stage": "approach"}  # fmt: skip
    status = {
        "level": 0 if ok else 2,
        "name": "uuv_casadi/controller",
        "message": "",
        "hardware_id": "",
        "values": [{"key": k, "value": v} for k, v in values.items()],
    }
    return (
        tp.DIAGNOSTICS,
        tp.TYPES[tp.DIAGNOSTICS],
        ns,
        {"header": m.header(ns, ""), "status": [status]},
    )


@pytest.mark.parametrize("width", [13, 0])
def test_a_log_with_padded_diagnostics_values_still_replays(tmp_path, width):
    """Before 2026-12-25 a log's diagnostics numbers were right-aligned in 13 characters
    ("%13.6g"): such a log reads as a plain one (the solver's ok and failed steps)."""
    log = tmp_path / "old.mcap"
    step = m.nanoseconds(0.25)
    messages = [_nav(k * step) for k in range(5)]
    messages += [_diagnostics(k * step, k != 2, width) for k in range(5)]
    _write_log(log, sorted(messages, key=lambda item: item[2]))
    inputs = read_inputs(log)
    assert inputs.solver_ok == {k * step: k != 2 for k in range(5)}
