"""The MCAP log and the replay: a run's log read back with the mcap libraries matches its
timeseries; replaying it reproduces the run's estimates and stage decisions; a log laid out
otherwise replays through a topic map; bad logs give counted warnings or one line."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from uuv_casadi.cli import main
from uuv_casadi.errors import UserError
from uuv_casadi.fieldlog import messages as m
from uuv_casadi.fieldlog import topics as tp
from uuv_casadi.fieldlog.reader import read_inputs
from uuv_casadi.fieldlog.recorder import McapRecorder
from uuv_casadi.fieldlog.replay import replay
from uuv_casadi.fieldlog.schemas import schema_text
from uuv_casadi.fieldlog.topics import TopicMap, load_topic_map
from uuv_casadi.frames import euler_angles, quaternion
from uuv_casadi.simulation.mission_loop import run_mission
from uuv_casadi.simulation.registry import build_controller

pytest.importorskip("mcap_ros2", reason="needs the [mcap] extra")

from mcap.reader import make_reader
from mcap.writer import Writer
from mcap_ros2._dynamic import serialize_dynamic
from mcap_ros2.decoder import DecoderFactory


@pytest.fixture(scope="module")
def recorded_run(scenario, tmp_path_factory):
    """The paper run (qlpv_mpc, the config's seed) with its log."""
    path = tmp_path_factory.mktemp("fieldlog") / "run.mcap"
    controller = build_controller(scenario, "qlpv_mpc")
    recorder = McapRecorder(path, scenario, "qlpv_mpc", scenario.settings.simulation.seed)
    try:
        result = run_mission(scenario, controller, "qlpv_mpc", observer=recorder)
    finally:
        recorder.close()
        controller.close()
    return result, path


@pytest.fixture(scope="module")
def recorded_messages(recorded_run):
    """The recorded run's log decoded once: (summary, [(topic, log time, message)])."""
    return _messages(recorded_run[1])


def _messages(path: Path):
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        decoded = [
            (c.topic, msg.log_time, ros) for _, c, msg, ros in reader.iter_decoded_messages()
        ]
    return summary, decoded


@pytest.mark.slow
def test_a_runs_log_reads_back_as_its_timeseries_says(recorded_run, recorded_messages):
    result, _ = recorded_run
    ts = result.timeseries()
    steps = len(ts["t"])
    summary, decoded = recorded_messages
    assert summary is not None and summary.chunk_indexes and summary.statistics
    assert {c.topic for c in summary.channels.values()} == {t.name for t in tp.TOPICS}
    assert {s.name for s in summary.schemas.values()} == {t.type for t in tp.TOPICS}
    by_topic: dict[str, list] = {}
    for topic, ns, ros in decoded:
        by_topic.setdefault(topic, []).append((ns, ros))
    counts = summary.statistics.channel_message_counts
    per_step = ("/uuv/odometry/truth", "/mothership/pose/truth", "/controller/wrench",
                "/uuv/thrusters", "/controller/diagnostics", "/controller/reference",
                "/scene/markers", tp.FEEDBACK)  # fmt: skip
    stamps = [m.nanoseconds(t) for t in ts["t"]]
    for topic in per_step:
        assert [ns for ns, _ in by_topic[topic]] == stamps, topic
    assert len(by_topic[tp.ROD_TIP]) == steps + 1  # every decision, the docking one too
    truth = [ros.pose.pose.position for _, ros in by_topic["/uuv/odometry/truth"]]
    assert [p.x for p in truth] == ts["x"].tolist() and [p.z for p in truth] == ts["z"].tolist()
    wrench = [ros.wrench.force.x for _, ros in by_topic["/controller/wrench"]]
    assert wrench == ts["tau_u"].tolist()
    thrust = [ros.data[0] for _, ros in by_topic["/uuv/thrusters"]]
    assert thrust == ts["T1"].tolist()
    stages = [ros.data for _, ros in by_topic["/mission/stage"]]
    assert stages == [*dict.fromkeys(ts["stage"]), "docked"]
    # navigation: t = 0 and every sensor tick of every period
    tick_s = 0.05
    ticks = sum(max(1, round(dt / tick_s)) for dt in np.diff(np.append(ts["t"], ts["t"][-1])))
    assert abs(len(by_topic[tp.NAVIGATION]) - 1 - ticks) <= 2
    used = len(by_topic[tp.USBL_FIX]) + len(by_topic[tp.CAMERA_FIX])
    assert used == result.estimator["accepted"]
    estimates = by_topic["/mothership/estimate"]  # one per instant with a used fix
    assert 0.5 * used < len(estimates) <= used
    assert all(m.stamp_ns(ros) <= ns for ns, ros in estimates)  # at the filter's own time
    assert counts[summary_channel(summary, tp.USBL_DETAIL)] == len(by_topic[tp.USBL_FIX]) + len(
        by_topic.get(tp.USBL_REJECTED, [])
    )


def summary_channel(summary, topic: str) -> int:
    return next(i for i, c in summary.channels.items() if c.topic == topic)


@pytest.mark.slow
def test_replaying_a_runs_log_reproduces_its_estimates_and_decisions(recorded_run, scenario):
    result, path = recorded_run
    ts = result.timeseries()
    out = replay(read_inputs(path), scenario)
    n = len(ts["t"])
    assert out.warnings == {}
    assert len(out.rows) == n + 1  # the run's decisions, and the one that docked
    assert [r["stage"] for r in out.rows[:n]] == ts["stage"].tolist()
    assert [r["t"] for r in out.rows[:n]] == ts["t"].tolist()
    for name in ("est_ms_x", "est_ms_y", "est_ms_z", "est_ms_psi", "trk_x", "trk_y", "trk_psi"):
        replayed = np.array([r[name] for r in out.rows[:n]])
        np.testing.assert_allclose(replayed, ts[name], rtol=0, atol=1e-12, err_msg=name)
    assert out.final_stage == "docked"
    assert [(e["t"], e["kind"]) for e in out.events] == [(e["t"], e["kind"]) for e in result.events]
    counts, original = dict(out.estimator), dict(result.estimator)
    nis, nis0 = counts.pop("consistency"), original.pop("consistency")
    assert counts == original
    assert nis["fixes"] == nis0["fixes"]
    assert math.isclose(nis["nis_per_dof_mean"], nis0["nis_per_dof_mean"], rel_tol=1e-12)


@pytest.mark.slow
def test_the_controller_open_loop_on_a_replay_gives_the_runs_commands(recorded_run, scenario):
    """The same controller on the replayed navigation, reference, current estimate and rpm
    feedback: the run's commands to 1e-9 N (the angles pass through quaternions, 1e-16
    rad), every step solved, the same stages."""
    result, path = recorded_run
    ts = result.timeseries()
    n = len(ts["t"])
    controller = build_controller(scenario, "qlpv_mpc")
    try:
        out = replay(read_inputs(path), scenario, controller)
    finally:
        controller.close()
    for name in ("tau_u", "tau_v", "tau_w", "tau_q", "tau_r"):
        commands = np.array([r[name] for r in out.rows[:n]])
        np.testing.assert_allclose(commands, ts[name], rtol=0, atol=1e-9, err_msg=name)
    assert all(r["solver_ok"] for r in out.rows[:n])
    assert [r["stage"] for r in out.rows[:n]] == ts["stage"].tolist()


def test_the_replay_command_writes_its_files_and_a_log(recorded_run, tmp_path, capsys):
    _, path = recorded_run
    out = tmp_path / "replay"
    assert (
        main(["replay", str(path), "--config", "configs/paper_docking.yaml", "--out", str(out)])
        == 0
    )
    said = capsys.readouterr().out
    assert "final stage docked" in said
    for name in ("replay.csv", "fixes.csv", "events.json", "estimator.json", "replay.png"):
        assert (out / name).is_file(), name
    _, decoded = _messages(out / "replay.mcap")
    stages = [ros.data for topic, _, ros in decoded if topic == "/replay/mission/stage"]
    assert stages[0] == "long_range" and stages[-1] == "docked"
    rows = (out / "replay.csv").read_text().splitlines()
    references = sum(1 for t, _, _ in decoded if t == "/replay/reference")
    assert len(rows) == 1 + references + 1  # header, every planned step, the docking decision


def _write_log(path: Path, messages: list[tuple[str, str, int, dict]], cut: int | None = None):
    """A log with the mcap library: (topic, type, log time ns, message dict) each."""
    with path.open("wb") as f:
        writer = Writer(f)
        writer.start(profile="ros2", library="test")
        schemas, channels, encoders = {}, {}, {}
        for topic, kind, ns, message in messages:
            if kind not in schemas:
                text = schema_text(kind) if kind in tp.TYPES.values() or "/" in kind else kind
                schemas[kind] = writer.register_schema(kind, "ros2msg", text.encode())
                encoders[kind] = serialize_dynamic(kind, text)[kind]
            if topic not in channels:
                channels[topic] = writer.register_channel(topic, "cdr", schemas[kind])
            writer.add_message(channels[topic], ns, encoders[kind](message), ns)
        writer.finish()
    if cut is not None:
        data = path.read_bytes()
        path.write_bytes(data[:cut])


@pytest.mark.slow
def test_a_log_laid_out_otherwise_replays_through_a_topic_map(recorded_run, scenario, tmp_path):
    """Navigation on /nav/odom, the USBL as nav_msgs/Odometry absolute fixes in the earth
    frame, the camera on /dock/pose, no fix details (stamps, confidence 1): a bag's layout."""
    _, path = recorded_run
    inputs = read_inputs(path)
    end = m.nanoseconds(150.0)
    messages = []
    for ns, nav in inputs.navigation:
        if ns <= end:
            eta, nu = nav[:6], nav[6:]
            messages.append(
                ("/nav/odom", tp.ODOMETRY, ns, m.odometry(ns, "map_ned", "base", eta, nu))
            )
    navigation = dict(inputs.navigation)
    for fix in inputs.fixes:
        if fix.ns > end:
            continue
        if fix.source.value == "usbl":
            own = navigation[fix.ns][:3]  # delivered on a navigation tick
            absolute = (*(fix.position_m + own), 0.0, 0.0, fix.heading_rad)
            msg = m.odometry(fix.stamp_ns, "map_ned", "ship", absolute, [0.0] * 6)
            msg["pose"]["covariance"] = m.covariance([*(fix.sigma_m**2), 0, 0, 0])
            messages.append(("/usbl/odom", tp.ODOMETRY, fix.ns, msg))
        else:
            pose = {
                "pose": m.pose((*fix.position_m, 0, 0, fix.heading_rad)),
                "covariance": [0.0] * 36,
            }
            msg = {"header": m.header(fix.stamp_ns, "uuv_ned"), "pose": pose}
            messages.append(("/dock/pose", tp.POSE_COV, fix.ns, msg))
    messages.sort(key=lambda item: item[2])
    log = tmp_path / "bag.mcap"
    _write_log(log, messages)
    topic_map = tmp_path / "map.yaml"
    topic_map.write_text(yaml.safe_dump({
        "navigation": "/nav/odom",
        "usbl": [{"topic": "/usbl/odom", "type": "nav_msgs/msg/Odometry"}],
        "camera": "/dock/pose", "usbl_detail": [], "camera_detail": [], "current": [],
        "rod_tip": [], "diagnostics": [], "earth_frame": "map_ned",
    }))  # fmt: skip
    out = replay(read_inputs(log, load_topic_map(topic_map)), scenario)
    own = replay(read_inputs(path), scenario)
    assert "rod_tip: no contact topic (docking cannot be seen)" in out.warnings
    assert out.estimator["accepted"] > 100
    # Until the camera sees the lights the same USBL fixes (stamps rounded to ns, positions
    # made absolute and back) give the same ship to micrometres; after, every camera fix
    # counts at confidence 1 (the bag has none), so fixes the run ignored below
    # min_confidence are used: the same ship to decimetres.
    first_camera = min(f["t"] for f in out.fixes if f["source"] == "optical")
    pairs = [(a, b) for a, b in zip(out.rows, own.rows, strict=False) if np.isfinite(a["est_ms_x"])]
    assert len(pairs) > 400
    for axis in ("x", "y", "z"):
        early = max(
            abs(a[f"est_ms_{axis}"] - b[f"est_ms_{axis}"])
            for a, b in pairs
            if a["t"] < first_camera
        )
        late = max(abs(a[f"est_ms_{axis}"] - b[f"est_ms_{axis}"]) for a, b in pairs)
        assert early < 1e-6 and late < 0.25, (axis, early, late)


def _nav(ns: int, x: float = 0.0) -> tuple[str, str, int, dict]:
    return (
        tp.NAVIGATION,
        tp.ODOMETRY,
        ns,
        m.odometry(ns, "earth", "uuv", (x, 0, 5, 0, 0, 0), [0.0] * 6),
    )


def test_out_of_order_duplicated_and_malformed_messages_are_counted(scenario, tmp_path):
    log = tmp_path / "log.mcap"
    second = m.nanoseconds(0.25)
    messages = [_nav(0), _nav(second * 2), _nav(second), _nav(second), _nav(second * 3)]
    _write_log(log, messages)
    inputs = read_inputs(log)
    warnings = " | ".join(inputs.warnings)
    assert "out of order" in warnings and "duplicated" in warnings
    assert inputs.warnings[f"{tp.NAVIGATION}: duplicated messages (dropped)"] == 1
    assert [ns for ns, _ in inputs.navigation] == [0, second, 2 * second, 3 * second]
    result = replay(inputs, scenario)
    assert result.rows and result.rows[-1]["t"] == pytest.approx(0.75)


def test_a_message_missing_fields_is_dropped_and_counted(tmp_path):
    log = tmp_path / "log.mcap"
    short = (
        "std_msgs/Header header\n"
        + "=" * 80
        + "\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
        + "=" * 80
        + "\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
    )
    with log.open("wb") as f:
        writer = Writer(f)
        writer.start(profile="ros2", library="test")
        good = writer.register_schema(tp.ODOMETRY, "ros2msg", schema_text(tp.ODOMETRY).encode())
        bad = writer.register_schema(tp.ODOMETRY, "ros2msg", short.encode())
        a = writer.register_channel(tp.NAVIGATION, "cdr", good)
        b = writer.register_channel("/other/navigation", "cdr", bad)
        encode = serialize_dynamic(tp.ODOMETRY, schema_text(tp.ODOMETRY))[tp.ODOMETRY]
        writer.add_message(a, 0, encode(_nav(0)[3]), 0)
        writer.add_message(
            b,
            10,
            serialize_dynamic(tp.ODOMETRY, short)[tp.ODOMETRY]({"header": m.header(10, "")}),
            10,
        )
        writer.finish()
    inputs = read_inputs(log, TopicMap(navigation=(tp.NAVIGATION, "/other/navigation")))
    assert (
        inputs.warnings["/other/navigation: messages missing a field or malformed (dropped)"] == 1
    )
    assert len(inputs.navigation) == 1


def test_a_type_that_is_not_its_input_is_one_line(tmp_path):
    log = tmp_path / "log.mcap"
    _write_log(log, [_nav(0), ("/usbl", "std_msgs/msg/String", 5, {"data": "x"})])
    with pytest.raises(
        UserError, match=r"topic /usbl: type std_msgs/msg/String cannot be read as usbl"
    ):
        read_inputs(log, TopicMap(usbl=("/usbl",)))


def test_a_topic_in_another_encoding_is_one_line(tmp_path):
    log = tmp_path / "log.mcap"
    with log.open("wb") as f:
        writer = Writer(f)
        writer.start(profile="", library="test")
        schema = writer.register_schema(tp.ODOMETRY, "jsonschema", b"{}")
        channel = writer.register_channel(tp.NAVIGATION, "json", schema)
        writer.add_message(channel, 0, b"{}", 0)
        writer.finish()
    with pytest.raises(UserError, match=r"encoding json / jsonschema cannot be decoded"):
        read_inputs(log)


def test_a_truncated_log_replays_what_it_holds_and_says_so(recorded_run, scenario, tmp_path):
    _, path = recorded_run
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 3])
    inputs = read_inputs(cut)
    assert any("truncated" in w for w in inputs.warnings)
    result = replay(inputs, scenario)
    assert 10 < result.rows[-1]["t"] < 431


def test_no_navigation_and_missing_topics_are_said(tmp_path, scenario):
    log = tmp_path / "log.mcap"
    _write_log(log, [("/other", "std_msgs/msg/String", 0, {"data": "x"})])
    with pytest.raises(UserError, match="no navigation to replay"):
        read_inputs(log)
    _write_log(log, [_nav(0), _nav(m.nanoseconds(0.25))])
    inputs = read_inputs(log)
    missing = f"usbl: topic {tp.USBL_FIX} is not in the log (and 1 more like it)"
    assert inputs.warnings[missing] == 2  # one line per input, its topics counted


@pytest.mark.parametrize(
    "text, message",
    [
        ("navigation: /a\nbogus: /b\n", "unknown key 'bogus'"),
        ("usbl: [{topic: /u, type: std_msgs/msg/String}]\n", "cannot be read as usbl"),
        ("[1, 2]\n", "expected a mapping"),
    ],
)
def test_a_bad_topic_map_is_one_line(tmp_path, capsys, text, message):
    topic_map = tmp_path / "map.yaml"
    topic_map.write_text(text)
    log = tmp_path / "log.mcap"
    _write_log(log, [_nav(0)])
    code = main(
        ["replay", str(log), "--config", "configs/paper_docking.yaml", "--topics", str(topic_map)]
    )
    err = capsys.readouterr().err.strip()
    assert code == 2 and message in err and len(err.splitlines()) == 1 and str(topic_map) in err


def test_quaternions_are_scipys_zyx_euler_angles():
    rng = np.random.default_rng(1)
    for phi, theta, psi in rng.uniform([-3, -1.5, -3], [3, 1.5, 3], (50, 3)):
        q = quaternion(phi, theta, psi)
        expected = Rotation.from_euler("ZYX", [psi, theta, phi]).as_quat()
        np.testing.assert_allclose(np.abs(q), np.abs(expected), atol=1e-14)
        np.testing.assert_allclose(euler_angles(*q), (phi, theta, psi), atol=1e-12)


@pytest.mark.parametrize(
    "kind", ["nav_msgs/msg/Odometry", "nav_msgs/msg/Path", "diagnostic_msgs/msg/DiagnosticArray"]
)
def test_a_template_writes_the_bytes_the_library_writes(kind):
    """Numbers, stamps and texts patched into a template equal the library's own encoding
    of the same message, for random values (a stamp's sec and nanosec, a text's width)."""
    from uuv_casadi.fieldlog.encoding import Template

    encode = serialize_dynamic(kind, schema_text(kind))[kind]
    rng = np.random.default_rng(7)

    def odometry(f, s):
        return {"header": {"stamp": {"sec": s[0][0], "nanosec": s[0][1]}, "frame_id": "earth"},
                "child_frame_id": "uuv",
                "pose": {"pose": {"position": {"x": f[0], "y": f[1], "z": f[2]},
                                  "orientation": {"x": f[3], "y": f[4], "z": f[5], "w": f[6]}},
                         "covariance": [f[7]] + [0.0] * 35},
                "twist": {"twist": {"linear": {"x": f[8], "y": f[9], "z": f[10]},
                                    "angular": {"x": f[11], "y": f[12], "z": f[13]}},
                          "covariance": [0.0] * 36}}  # fmt: skip

    def path(f, s):
        poses = [{"header": {"stamp": {"sec": s[k + 1][0], "nanosec": s[k + 1][1]},
                             "frame_id": "earth"},
                  "pose": {"position": {"x": f[7 * k], "y": f[7 * k + 1], "z": f[7 * k + 2]},
                           "orientation": {"x": f[7 * k + 3], "y": f[7 * k + 4],
                                           "z": f[7 * k + 5], "w": f[7 * k + 6]}}}
                 for k in range(30)]  # fmt: skip
        return {"header": {"stamp": {"sec": s[0][0], "nanosec": s[0][1]}, "frame_id": "earth"},
                "poses": poses}  # fmt: skip

    def status(f, s, texts):
        values = [{"key": f"k{i}", "value": t} for i, t in enumerate(texts)]
        return {"header": {"stamp": {"sec": s[0][0], "nanosec": s[0][1]}, "frame_id": ""},
                "status": [{"level": 0, "name": "n", "message": "ok", "hardware_id": "",
                            "values": values}]}  # fmt: skip

    shapes = {
        "nav_msgs/msg/Odometry": (odometry, 14, 1, ()),
        "nav_msgs/msg/Path": (path, 210, 31, ()),
        "diagnostic_msgs/msg/DiagnosticArray": (status, 0, 1, (13, 13, 5)),
    }
    build, n_floats, n_stamps, widths = shapes[kind]
    template = Template(encode, build, n_floats, n_stamps, widths)
    for _ in range(20):
        floats = rng.normal(0, 1e3, n_floats).tolist()
        stamps_ns = rng.integers(0, 2**31 * 10**9 // 2, n_stamps).tolist()
        texts = [f"{rng.normal():>{w}.3g}"[-w:] for w in widths]
        pairs = [divmod(ns, 1_000_000_000) for ns in stamps_ns]
        expected = bytes(encode(build(floats, pairs, texts) if widths else build(floats, pairs)))
        assert template(floats, stamps_ns, texts) == expected


@pytest.mark.slow
def test_every_count_of_rejected_fixes_is_the_same(
    recorded_run, recorded_messages, scenario, tmp_path
):
    """Rejected fixes: one count of one definition (docs/fieldlog.md#counts): a fix delivered
    and not used, for any reason. The run's estimator counts, its log's */fix_rejected
    messages, the replay's fixes.csv rows with used = False and the replay's counts agree;
    the reasons add up to it."""
    result, path = recorded_run
    counts = result.estimator
    _, decoded = recorded_messages
    topics = [topic for topic, _, _ in decoded]
    in_log = sum(topics.count(f"/uuv/{s}/fix_rejected") for s in ("usbl", "camera"))
    used_in_log = sum(topics.count(f"/uuv/{s}/fix") for s in ("usbl", "camera"))
    assert counts["rejected"] == in_log and counts["used"] == used_in_log
    assert counts["delivered"] == counts["used"] + counts["rejected"]
    reasons = ("gated", "low_confidence", "invalid", "skipped_no_navigation", "too_old")
    assert counts["rejected"] == sum(counts[r] for r in reasons)
    assert counts["rejected"] > counts["gated"] > 0  # the two definitions differ on this run
    out = tmp_path / "replay"
    main(["replay", str(path), "--config", "configs/paper_docking.yaml", "--out", str(out)])
    with (out / "fixes.csv").open() as file:
        unused = sum(row["used"] == "False" for row in csv.DictReader(file))
    replayed = json.loads((out / "estimator.json").read_text())["estimator"]
    assert unused == replayed["rejected"] == counts["rejected"]


@pytest.mark.slow
def test_the_log_has_rep105_frames_and_the_navigations_stated_covariance(
    recorded_messages, scenario
):
    """REP-103/105 beside the NED frames: map -> odom (static, no drift) -> base_link (the
    navigated pose in ENU with a FLU body) on /tf, odom_ned and base_link_frd twins on
    /tf_static; composed, map -> odom -> base_link is map -> earth -> uuv_nav with the
    body's y and z flipped. /uuv/navigation's covariance is the sensor's stated noise."""
    _, decoded = recorded_messages
    (static,) = [ros for topic, _, ros in decoded if topic == "/tf_static"]
    edges = {(t.header.frame_id, t.child_frame_id): t.transform for t in static.transforms}
    assert {
        ("map", "earth"),
        ("map", "odom"),
        ("odom", "odom_ned"),
        ("base_link", "base_link_frd"),
    } <= set(edges)

    def rotation(tf) -> Rotation:
        r = tf.rotation
        return Rotation.from_quat([r.x, r.y, r.z, r.w])

    def point(tf) -> np.ndarray:
        v = tf.translation
        return np.array([v.x, v.y, v.z])

    tfs = [ros for topic, _, ros in decoded if topic == "/tf" and len(ros.transforms) > 1]
    checked = 0
    for message in tfs[:: max(1, len(tfs) // 50)]:
        by_child = {t.child_frame_id: t for t in message.transforms}
        base, nav = by_child["base_link"], by_child["uuv_nav"]
        assert base.header.frame_id == "odom" and nav.header.frame_id == "earth"
        map_earth, map_odom = edges[("map", "earth")], edges[("map", "odom")]
        via_earth = rotation(map_earth) * rotation(nav.transform)
        via_odom = rotation(map_odom) * rotation(base.transform)
        flip = Rotation.from_rotvec([np.pi, 0.0, 0.0])  # FLU -> FRD
        np.testing.assert_allclose((via_odom * flip).as_matrix(), via_earth.as_matrix(), atol=1e-9)
        np.testing.assert_allclose(
            rotation(map_odom).apply(point(base.transform)),
            rotation(map_earth).apply(point(nav.transform)),
            atol=1e-9,
        )
        checked += 1
    assert checked >= 10
    sigma = scenario.settings.sensors.navigation.sigmas()
    navigation = next(ros for topic, _, ros in decoded if topic == tp.NAVIGATION)
    pose_cov = np.array(navigation.pose.covariance).reshape(6, 6)
    twist_cov = np.array(navigation.twist.covariance).reshape(6, 6)
    np.testing.assert_allclose(np.diag(pose_cov), sigma[:6] ** 2)
    np.testing.assert_allclose(np.diag(twist_cov), sigma[6:] ** 2)
    assert np.all(np.diag(pose_cov) > 0)


@pytest.mark.slow
def test_clock_carries_the_simulated_time_of_every_control_step(recorded_messages):
    _, decoded = recorded_messages
    clock = [(ns, ros.clock) for topic, ns, ros in decoded if topic == "/clock"]
    truth = [ns for topic, ns, _ in decoded if topic == "/uuv/odometry/truth"]
    assert [ns for ns, _ in clock] == truth and len(truth) > 100
    assert all(c.sec * 1_000_000_000 + c.nanosec == ns for ns, c in clock)


@pytest.mark.slow
def test_rosbags_decodes_every_message_of_a_runs_log(recorded_run, recorded_messages):
    """rosbags (pure-Python rosbag2, its own CDR deserialiser and message parser, nothing
    of mcap_ros2's) decodes every message of the run's log from the schemas the log
    carries, each to the fields the mcap reader gives: the navigation's non-zero
    covariance and the map -> odom -> base_link chain included."""
    rosbags_typesys = pytest.importorskip("rosbags.typesys", reason="needs rosbags")
    import re

    store = rosbags_typesys.get_typestore(rosbags_typesys.Stores.EMPTY)
    separator = re.compile(r"^=+\s*$", re.M)  # between a ros2msg schema's definitions
    with recorded_run[1].open("rb") as f:
        summary = make_reader(f).get_summary()
    for schema in summary.schemas.values():
        assert schema.encoding == "ros2msg"
        first, *others = separator.split(schema.data.decode())
        types = rosbags_typesys.get_types_from_msg(first, schema.name)
        for part in others:
            head, _, body = part.strip().partition("\n")
            types.update(rosbags_typesys.get_types_from_msg(body, head.removeprefix("MSG: ")))
        store.register(types)
    _, decoded = recorded_messages
    with recorded_run[1].open("rb") as f:
        raw = [(s.name, c.topic, m.data) for s, c, m in make_reader(f).iter_messages()]
    assert len(raw) == len(decoded) > 1000
    chain, covariance = set(), None
    for (name, topic, data), (topic_mcap, _, ros) in zip(raw, decoded, strict=True):
        message = store.deserialize_cdr(data, name)
        assert topic == topic_mcap
        if topic in ("/tf", "/tf_static"):  # map -> odom is static
            chain |= {(t.header.frame_id, t.child_frame_id) for t in message.transforms}
        if topic == tp.NAVIGATION and covariance is None:
            covariance = np.asarray(message.pose.covariance)
            np.testing.assert_array_equal(covariance, np.asarray(ros.pose.covariance))
    assert {("map", "odom"), ("odom", "base_link")} <= chain
    assert covariance is not None and np.all(np.diag(covariance.reshape(6, 6)) > 0)
