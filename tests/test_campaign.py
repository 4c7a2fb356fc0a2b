"""Monte Carlo campaigns: Wilson intervals, reproducible trials, strict campaign sections,
resumable trial logs, and a real Dask campaign that survives a killed worker and a killed
client."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from uuv_casadi.campaign.figures import plot_polar, plot_terminal_histograms
from uuv_casadi.campaign.runner import TrialLog, run_campaign, trial_columns
from uuv_casadi.campaign.summary import summarise, summary_markdown, wilson_interval
from uuv_casadi.campaign.trials import replay_scenario, run_trial, trial_parameters, trial_scenario
from uuv_casadi.cli import main
from uuv_casadi.codegen.compiled import cache_entry, install_cache_entry
from uuv_casadi.codegen.controller_export import install_sil_program, shipped_sil_program
from uuv_casadi.errors import ConfigError, UserError
from uuv_casadi.reporting import comparison_table, mission_metrics
from uuv_casadi.scenario import load_scenario
from uuv_casadi.scenario.resolved import flies_the_paper_vehicle
from uuv_casadi.scenario.sampling import TABLE3_CURRENTS, CampaignConfig, CurrentSampling
from uuv_casadi.scenario.sampling import OpticalFaultSampling as Faults
from uuv_casadi.simulation.mission_loop import run_mission
from uuv_casadi.simulation.registry import build_controller, sil_build

from .conftest import ROOT

TABLE3_CONFIG = ROOT / "configs" / "montecarlo_table3.yaml"


def _write_config(tmp_path: Path, mutate=None, name: str = "campaign.yaml") -> Path:
    """montecarlo_table3.yaml with absolute model paths, optionally mutated, in tmp_path."""
    data = yaml.safe_load(TABLE3_CONFIG.read_text())
    data["vehicle"] = str(ROOT / "models" / "han2025_uuv.yaml")
    data["mothership"] = str(ROOT / "models" / "mothership.yaml")
    if mutate is not None:
        mutate(data)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


# --- Wilson interval ------------------------------------------------------------------------


def test_wilson_interval_matches_hand_computed_values():
    # 19 of 20 (the paper's sea trials), z = 1.959964: centre = (0.95 + z^2/40) / (1 + z^2/20)
    # = 0.877495, half-width = z / (1 + z^2/20) * sqrt(0.95 * 0.05 / 20 + z^2 / 1600) = 0.113625
    lo, hi = wilson_interval(19, 20)
    assert lo == pytest.approx(0.763869, abs=2e-6)
    assert hi == pytest.approx(0.991120, abs=2e-6)
    # 0 of 10: lo = 0, hi = z^2/n / (1 + z^2/n) = 0.384146 / 1.384146 = 0.277533
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.277533), abs=2e-6)
    assert wilson_interval(10, 10) == pytest.approx((0.722467, 1.0), abs=2e-6)
    assert wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError, match="successes <= trials"):
        wilson_interval(3, 2)


def test_wilson_interval_agrees_with_scipy():
    stats = pytest.importorskip("scipy.stats")
    for k, n in ((19, 20), (198, 200), (1, 7), (50, 100)):
        ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
        assert wilson_interval(k, n) == pytest.approx((ci.low, ci.high), abs=1e-9)


# --- trial parameters -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def campaign() -> CampaignConfig:
    return load_scenario(TABLE3_CONFIG).settings.campaign


def test_trial_parameters_are_reproducible_and_order_independent(campaign):
    forward = [trial_parameters(campaign, i) for i in range(40)]
    order = list(range(40))
    random.Random(1).shuffle(order)
    again = dataclasses.replace(campaign)  # a new, equal object: nothing is cached in it
    shuffled = {i: trial_parameters(again, i) for i in order}
    assert [shuffled[i] for i in range(40)] == forward
    json.dumps(forward)  # plain JSON-safe values
    seeds = {p["mission_seed"] for p in forward}
    assert len(seeds) == 40
    other = trial_parameters(dataclasses.replace(campaign, seed=campaign.seed + 1), 0)
    assert other["mission_seed"] != forward[0]["mission_seed"]


def test_table3_conditions_cycle_and_ranges_are_respected(campaign):
    for i in (0, 9, 23, 199):
        p = trial_parameters(campaign, i)
        assert p["condition"] == i % 20
        assert (p["current_direction_deg"], p["current_speed_kn"]) == TABLE3_CURRENTS[i % 20]
        lo, hi = campaign.optical_faults.rate_hz
        assert lo <= p["optical_fault_rate_hz"] <= hi
        lo, hi = campaign.usbl_dropout_prob
        assert lo <= p["usbl_dropout_prob"] <= hi
    assert campaign.total_trials == 10 * len(TABLE3_CURRENTS)


def test_varying_one_more_quantity_leaves_the_others_unchanged(campaign):
    fewer = dataclasses.replace(campaign, optical_faults=None)
    more = dataclasses.replace(campaign, optical_faults=Faults(rate_hz=(0.1, 0.2)))
    a, b = trial_parameters(fewer, 7), trial_parameters(more, 7)
    assert "optical_fault_rate_hz" not in a and 0.1 <= b["optical_fault_rate_hz"] <= 0.2
    assert {k: b[k] for k in a} == a


def test_current_ranges_are_drawn_uniformly_within_bounds():
    ranged = CampaignConfig(
        seed=3, current=CurrentSampling(direction_deg=(-30.0, 30.0), speed_kn=(0.1, 0.7))
    )
    draws = [trial_parameters(ranged, i) for i in range(200)]
    directions = np.array([(p["current_direction_deg"] + 180.0) % 360.0 - 180.0 for p in draws])
    speeds = np.array([p["current_speed_kn"] for p in draws])
    assert directions.min() >= -30 and directions.max() <= 30 and np.ptp(directions) > 50
    assert speeds.min() >= 0.1 and speeds.max() <= 0.7 and "condition" not in draws[0]


def test_trial_scenario_applies_the_parameters():
    scenario = load_scenario(TABLE3_CONFIG)
    params = trial_parameters(scenario.settings.campaign, 5)
    trial, seed = trial_scenario(scenario, params)
    assert seed == params["mission_seed"]
    sim, sensors = trial.settings.simulation, trial.settings.sensors
    assert (sim.current.direction_deg, sim.current.speed_kn) == TABLE3_CURRENTS[5]
    a, period, phase = (
        params[k] for k in ("heave_amplitude_m", "heave_period_s", "heave_phase_rad")
    )
    ship = sim.mothership_motion.build(np.zeros(3))
    for t in (0.0, 100.0, 333.0):
        depth = 12.0 - a * math.sin(2 * math.pi * t / period + phase)
        assert ship.pose(t)[2] == pytest.approx(depth, abs=1e-9)
    base = scenario.settings
    assert sim.uuv_start.position_m[0] == pytest.approx(params["start_dx_m"])
    assert sim.uuv_start.position_m[2] == pytest.approx(6.0 + params["start_ddepth_m"])
    assert sim.uuv_start.heading_deg == pytest.approx(params["start_dheading_deg"])
    assert sensors.usbl.dropout_prob == params["usbl_dropout_prob"]
    assert sensors.usbl.noise_base_m == pytest.approx(
        base.sensors.usbl.noise_base_m * params["usbl_noise_scale"]
    )
    assert sensors.optical.outlier_rate_hz == params["optical_fault_rate_hz"]
    assert sensors.optical.outlier_size_m == params["optical_fault_size_m"]
    assert sensors.navigation.depth_noise_m == pytest.approx(
        base.sensors.navigation.depth_noise_m * params["nav_noise_scale"]
    )
    assert trial.settings.mpc == base.mpc  # the solvers (and their cache keys) are unchanged


def test_run_trial_replays_exactly_and_never_raises(tmp_path):
    def short(data):
        data["simulation"]["duration_s"] = 15.0

    path = _write_config(tmp_path, short)
    row = run_trial(str(path), 4, "pid")
    assert row["error"] is None and row["trial"] == 4 and row["controller"] == "pid"
    assert row["failure_cause"] == "not_docked" and len(row["trajectory"]["t"]) > 10
    scenario, seed = replay_scenario(load_scenario(path), 4)
    result = run_mission(scenario, build_controller(scenario, "pid"), "pid", seed)
    metrics = mission_metrics(scenario, result)
    assert metrics["terminal_error"]["y_m"] == row["terminal_error_y_m"]
    broken = run_trial(str(tmp_path / "missing.yaml"), 0, "pid")
    assert broken["success"] is False and "cannot read file" in broken["error"]
    assert "\n" not in broken["error"]


# --- strict campaign sections ---------------------------------------------------------------


def _campaign_set(key: str, value):
    def mutate(data):
        *parents, leaf = key.split(".")
        node = data["campaign"]
        for part in parents:
            node = node[part]
        node[leaf] = value

    return mutate


BAD_SECTIONS = [
    (_campaign_set("current.set", "table4"), r"campaign\.current\.set: expected one of 'table3'"),
    (_campaign_set("colour", "red"), r"campaign\.colour: unknown key"),
    (_campaign_set("trials", 50), r"campaign\.trials_per_condition: give either trials or"),
    (_campaign_set("seed", -1), r"campaign\.seed: expected a seed >= 0"),
    (_campaign_set("usbl_dropout_prob", [0.0, 1.5]), r"campaign\.usbl_dropout_prob: .*within"),
    (_campaign_set("usbl_dropout_prob", [0.3]), r"campaign\.usbl_dropout_prob: expected a list"),
    (_campaign_set("optical_faults.size_m", [4.0, 1.0]), r"optical_faults\.size_m: .*lo <= hi"),
    (_campaign_set("current", {"direction_deg": [0, 90]}), r"campaign\.current\.speed_kn: miss"),
    (_campaign_set("mothership_heave.amplitude_m", [0.5, 20.0]), r"heave\.amplitude_m: .*within"),
    (_campaign_set("uuv_start_offset.x_m", "wide"), r"uuv_start_offset\.x_m: expected a list"),
]


@pytest.mark.parametrize(("mutate", "message"), BAD_SECTIONS)
def test_malformed_campaign_section_names_file_and_key(tmp_path, mutate, message):
    path = _write_config(tmp_path, mutate)
    with pytest.raises(ConfigError, match=message) as info:
        load_scenario(path)
    assert str(info.value).startswith(str(path))


def test_cli_reports_a_malformed_campaign_in_one_line_before_running(tmp_path, capsys):
    path = _write_config(tmp_path, _campaign_set("noise_scale.usbl", [-1.0, 2.0]))
    out = tmp_path / "out"
    assert main(["montecarlo", str(path), "--trials", "2", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{path}: campaign.noise_scale.usbl: expected a range" in err[0]
    assert not out.exists()


def test_cli_rejects_bad_arguments_before_running(tmp_path, capsys):
    path = _write_config(tmp_path)
    for extra, message in (
        (["--controller", "nmpc"], "unknown controller 'nmpc'"),
        (["--trials", "0"], "--trials: expected a positive number"),
        (["--workers", "0"], "--workers: expected a positive number"),
    ):
        args = ["montecarlo", str(path), "--out", str(tmp_path / "o"), "--quiet", *extra]
        assert main(args) == 2
        assert message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


# --- trial log and summary ------------------------------------------------------------------


def test_trial_log_drops_a_partial_last_line_and_checks_its_columns(tmp_path):
    log = TrialLog(tmp_path / "trials.csv", ["trial", "controller", "success", "x"])
    with log.appender() as append:
        append({"trial": 0, "controller": "pid", "success": True, "x": 0.5})
        append({"trial": 1, "controller": "pid", "success": False, "x": None})
    with log.path.open("a") as f:
        f.write("2,pid,Tr")  # killed mid-write
    rows = log.read()
    assert rows == [
        {"trial": 0, "controller": "pid", "success": True, "x": 0.5},
        {"trial": 1, "controller": "pid", "success": False, "x": None},
    ]
    assert log.path.read_text().endswith("False,\n")
    with pytest.raises(UserError, match="columns differ"):
        TrialLog(log.path, ["trial", "controller"]).read()


def test_existing_campaign_needs_resume(tmp_path):
    path = _write_config(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / "trials.csv").write_text("trial\n")
    with pytest.raises(UserError, match="pass --resume"):
        run_campaign(path, trials=1, controllers=["pid"], out_dir=out, progress=False)


def _row(trial, controller, success, cause=None, error=None, ex=0.02):
    return {
        "trial": trial, "controller": controller, "condition": trial % 2,
        "current_direction_deg": 46.0 + 234.0 * (trial % 2), "current_speed_kn": 0.4,
        "success": success, "failure_cause": cause, "error": error,
        "terminal_error_x_m": ex if success else 3.0, "terminal_error_y_m": 0.01,
        "terminal_error_psi_deg": 0.2, "docking_time_s": 400.0 if success else None,
        "solve_ms_median": 0.4, "solve_ms_p99": 0.9, "wall_time_s": 5.0, "solver_failures": 0,
    }  # fmt: skip


def test_summary_counts_successes_causes_and_errors(tmp_path):
    rows = [_row(i, "qlpv_mpc", True, ex=0.01 * (i + 1)) for i in range(8)]
    rows += [_row(8, "qlpv_mpc", False, "collision"), _row(9, "qlpv_mpc", False, error="E: x")]
    rows += [_row(i, "pid", i % 2 == 0, None if i % 2 == 0 else "timeout") for i in range(10)]
    summary = summarise(rows, ["qlpv_mpc", "pid"], {"seed": 1})
    q = summary["controllers"]["qlpv_mpc"]
    assert (q["trials"], q["successes"], q["errors"]) == (9, 8, 1)
    assert q["wilson_95"] == pytest.approx(list(wilson_interval(8, 9)))
    assert q["failures_by_cause"] == {"collision": 1} and q["failed_trials"] == [8]
    assert q["terminal_error"]["x_m"]["median"] == pytest.approx(0.045)
    assert q["terminal_error"]["x_m"]["max"] == pytest.approx(0.08)
    p = summary["controllers"]["pid"]
    assert (p["successes"], p["failures_by_cause"]) == (5, {"timeout": 5})
    assert summary["by_condition"]["pid"]["1"] == {
        "direction_deg": 280.0, "speed_kn": 0.4, "trials": 5, "successes": 0,
    }  # fmt: skip
    json.dumps(summary, allow_nan=False)
    table = summary_markdown(summary)
    assert "| success rate [Wilson 95 %] | 88.9 % [56.5, 98.0] | 50.0 % [23.7, 76.3] |" in table
    assert "| 1 | 46 | 0.4 | 4/5 | 5/5 |" in table and "| 2 | 280 | 0.4 | 4/4 | 0/5 |" in table
    assert plot_polar(rows, ["qlpv_mpc", "pid"], tmp_path)[0].is_file()
    assert plot_terminal_histograms(rows, ["qlpv_mpc", "pid"], tmp_path)[0].is_file()


@pytest.mark.slow
def test_local_cluster_campaign_writes_rows_summary_and_figures(tmp_path):
    def short(data):
        data["simulation"]["duration_s"] = 15.0

    config = _write_config(tmp_path, short)
    out = tmp_path / "out"
    summary = run_campaign(config, 3, ["pid"], out, workers=1, progress=False, record="all")
    assert summary["controllers"]["pid"]["trials"] == 3
    logs = sorted(p.name for p in (out / "logs").iterdir())
    assert logs == ["pid-0.mcap", "pid-1.mcap", "pid-2.mcap"]  # --record all: every trial
    assert summary["controllers"]["pid"]["failures_by_cause"] == {"not_docked": 3}
    rows = (out / "trials.csv").read_text().splitlines()
    assert len(rows) == 4 and rows[0].startswith("trial,controller,mission_seed,condition,")
    for name in (
        "summary.md",
        "campaign_polar.png",
        "failed_trajectories.png",
        "failed/pid-2.json",
    ):
        assert (out / name).is_file()
    page = (out / "summary.html").read_text()
    assert page.count("<img ") == 2 and "data:image/png;base64," in page  # polar, failed
    assert "<td>success rate [Wilson 95 %]</td><td>0.0 % [0.0, 56.1]</td>" in page
    pq = pytest.importorskip("pyarrow.parquet")
    table = pq.read_table(out / "trials.parquet").to_pylist()
    logged = TrialLog(out / "trials.csv", trial_columns(load_scenario(config).settings.campaign))
    assert table == logged.read()  # the same typed rows as trials.csv
    again = run_campaign(config, 3, ["pid"], out, resume=True, progress=False)  # nothing to do
    assert again["controllers"] == summary["controllers"]
    assert (out / "trials.csv").read_text().count("\n") == 4
    with pytest.raises(UserError, match="campaign differs"):
        run_campaign(config, 3, ["pid"], out, resume=True, progress=False, seed=99)


# --- a real Dask campaign: scheduler, two workers, one killed; the client killed; resume ----


def _dask_command() -> list[str]:
    exe = Path(sys.executable).with_name("dask")
    if not exe.is_file():
        pytest.skip("the dask command is not installed next to this Python")
    return [str(exe)]


def _rows(path: Path) -> list[tuple[str, int]]:
    """(controller, trial) of the complete rows of trials.csv, in file order."""
    if not path.is_file():
        return []
    with path.open(newline="") as f:
        lines = [line for line in f.read().splitlines(keepends=True) if line.endswith("\n")]
    return [(r["controller"], int(r["trial"])) for r in csv.DictReader(lines)]


def _wait_for(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def _kill(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        pass


class _Cluster:
    """The processes of a loopback Dask test (scheduler, workers, campaigns), each logging
    to its own file in `logs`; `kill` ends them all."""

    def __init__(self, logs: Path, cwd: Path, env: dict[str, str]) -> None:
        self.logs, self.cwd, self.env = logs, cwd, env
        self.procs: list[subprocess.Popen] = []
        self.log_of: dict[int, Path] = {}

    def start(self, args: list[str], log: str) -> subprocess.Popen:
        with (self.logs / log).open("w") as sink:
            proc = subprocess.Popen(
                args, cwd=self.cwd, env=self.env, stdout=sink, stderr=subprocess.STDOUT,
                start_new_session=True,
            )  # fmt: skip
        self.procs.append(proc)
        self.log_of[proc.pid] = self.logs / log
        return proc

    def scheduler(self, dask: list[str]) -> str:
        """Start a scheduler on a free loopback port; its address."""
        scheduler_file = self.logs / "scheduler.json"
        self.start(
            [*dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--scheduler-file", str(scheduler_file), "--idle-timeout", "120"],
            "scheduler.log",
        )  # fmt: skip
        _wait_for(lambda: scheduler_file.is_file() and scheduler_file.stat().st_size, 30, "dask")
        time.sleep(0.2)
        return json.loads(scheduler_file.read_text())["address"]

    def worker(self, dask: list[str], address: str, folder: Path, log: str) -> subprocess.Popen:
        """Start one single-threaded worker with `folder` as its local directory."""
        args = [*dask, "worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard"]
        args += ["--host", "127.0.0.1", "--death-timeout", "60", "--local-directory", str(folder)]
        return self.start(args, log)

    def kill(self) -> None:
        for proc in reversed(self.procs):
            _kill(proc)


@pytest.mark.slow
def test_dask_campaign_survives_a_killed_worker_and_resumes(tmp_path):
    dask = _dask_command()

    def short(data):  # pid trials of ~1 s: long enough to kill things mid-campaign
        data["simulation"]["duration_s"] = 120.0
        data["controllers"]["default"] = "pid"

    config = _write_config(tmp_path, short)
    out = tmp_path / "out"
    csv_path = out / "trials.csv"
    env = {**os.environ, "UUV_CASADI_BUILD_DIR": str(tmp_path / "solvers")}
    cluster = _Cluster(tmp_path, tmp_path, env)

    def campaign(trials: int, *extra: str) -> subprocess.Popen:
        args = [sys.executable, "-m", "uuv_casadi.cli", "montecarlo", str(config)]
        args += ["--trials", str(trials), "--scheduler", address, "--out", str(out), "--quiet"]
        return cluster.start([*args, *extra], f"campaign-{len(cluster.procs)}.log")

    def finished(proc: subprocess.Popen, timeout: float) -> None:
        code = proc.wait(timeout=timeout)
        assert code == 0, cluster.log_of[proc.pid].read_text()[-3000:]

    try:
        address = cluster.scheduler(dask)
        workers = [
            cluster.worker(dask, address, tmp_path / f"w{k}", f"worker-{k}.log") for k in range(2)
        ]
        import distributed

        with distributed.Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)

        # 1. A worker is killed mid-campaign: Dask reruns its trial; nothing is lost.
        first = campaign(6)
        _wait_for(lambda: len(_rows(csv_path)) >= 1, 60, "the first trial")
        _kill(workers[0])
        finished(first, 90)
        done = _rows(csv_path)
        assert sorted(done) == [("pid", i) for i in range(6)]

        # 2. The campaign (client) is interrupted: the finished rows stay, the rest is missing.
        second = campaign(12, "--resume")
        _wait_for(lambda: len(_rows(csv_path)) >= 8 or second.poll() is not None, 90, "trials")
        second.send_signal(signal.SIGINT)
        second.wait(timeout=30)
        partial = _rows(csv_path)
        assert partial[:6] == done and len(set(partial)) == len(partial)
        assert second.returncode == 130 or len(partial) == 12, cluster.log_of[
            second.pid
        ].read_text()
        prefix = csv_path.read_text()

        # 3. --resume completes the set without redoing a finished trial.
        third = campaign(12, "--resume")
        finished(third, 90)
        final = _rows(csv_path)
        assert sorted(final) == [("pid", i) for i in range(12)]
        assert final[: len(partial)] == partial
        assert csv_path.read_text().startswith(prefix)
        summary = json.loads((out / "summary.json").read_text())
        assert (
            summary["controllers"]["pid"]["trials"] + summary["controllers"]["pid"]["errors"] == 12
        )
    finally:
        cluster.kill()


@pytest.mark.slow
def test_dask_worker_without_shared_file_system_runs_trials_identical_to_local(
    tmp_path, monkeypatch
):
    """A worker in an empty folder with its own empty solver cache; the config's folder and
    the parent's solver cache are deleted right after submission: the campaign completes
    with the QLPV-MPC and with the C controller in its own process (SIL), its rows equal
    trials flown in this process, and the worker compiled nothing (no compiler is on its
    PATH, no DAQP source in its cache)."""
    dask = _dask_command()
    config_dir = tmp_path / "config"
    config_dir.mkdir()

    def short(data):
        data["simulation"]["duration_s"] = 20.0
        data["controllers"]["default"] = "qlpv_mpc"

    config = _write_config(config_dir, short)
    for name in ("han2025_uuv.yaml", "mothership.yaml"):  # models beside it, deleted with it
        (config_dir / name).write_bytes((ROOT / "models" / name).read_bytes())
    data = yaml.safe_load(config.read_text())
    data["vehicle"], data["mothership"] = "han2025_uuv.yaml", "mothership.yaml"
    config.write_text(yaml.safe_dump(data, sort_keys=False))
    trials = 3
    columns = trial_columns(load_scenario(config).settings.campaign)
    names = ("qlpv_mpc", "sil")
    local = {n: [run_trial(str(config), i, n) for i in range(trials)] for n in names}

    parent_cache = tmp_path / "parent-solvers"
    controller = build_controller(load_scenario(config), "qlpv_mpc")
    for solver in controller.solvers.values():  # the parent's cache: just these entries
        install_cache_entry(solver.library.parent.name, cache_entry(solver.library), parent_cache)
    program = sil_build(load_scenario(config))
    install_sil_program(program.parents[1].name, shipped_sil_program(program), parent_cache)
    monkeypatch.setenv("UUV_CASADI_BUILD_DIR", str(parent_cache))
    worker_home = tmp_path / "worker-home"
    worker_home.mkdir()
    worker_cache = tmp_path / "worker-solvers"
    env = {**os.environ, "UUV_CASADI_BUILD_DIR": str(worker_cache), "PATH": str(worker_home)}
    cluster = _Cluster(tmp_path, worker_home, env)
    try:
        address = cluster.scheduler(dask)
        cluster.worker(dask, address, worker_home, "worker.log")
        import distributed

        with distributed.Client(address, timeout="30s") as client:
            client.wait_for_workers(1, timeout=60)

        shipped: list[str] = []

        def delete_everything_shared() -> None:
            import shutil

            shipped.extend(sorted(p.name for p in parent_cache.iterdir() if p.is_dir()))
            shutil.rmtree(config_dir)
            shutil.rmtree(parent_cache)

        out = tmp_path / "out"
        summary = run_campaign(
            config, trials, list(names), out, scheduler=address, progress=False,
            on_submitted=delete_everything_shared,
        )  # fmt: skip
    finally:
        cluster.kill()
    assert not config_dir.exists() and not parent_cache.exists()
    for name in names:
        assert summary["controllers"][name]["errors"] == 0, (tmp_path / "worker.log").read_text()
    rows = sorted(TrialLog(out / "trials.csv", columns).read(), key=lambda r: r["trial"])
    flown = [(r["controller"], r["trial"]) for r in rows]
    assert sorted(flown) == sorted((n, i) for n in names for i in range(trials))
    expected_rows = {(r["controller"], r["trial"]): r for n in names for r in local[n]}
    for row in rows:
        expected = expected_rows[row["controller"], row["trial"]]
        for key, value in expected.items():
            if key in ("wall_time_s", "solve_ms_median", "solve_ms_p99", "trajectory"):
                continue  # timings, and what only a failed trial's file holds
            if isinstance(value, float):
                assert row[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
            else:
                assert row[key] == value, key
    assert any(name.startswith("plant_grid_") for name in shipped)  # solvers and plant
    assert any(name.startswith("sil-") for name in shipped)  # and the SIL program
    assert sorted(p.name for p in worker_cache.iterdir() if p.is_dir()) == shipped


def test_a_shipped_solver_that_does_not_verify_is_refused(tmp_path):
    scenario = load_scenario(_write_config(tmp_path))
    solver = next(iter(build_controller(scenario, "qlpv_mpc").solvers.values()))
    entry = cache_entry(solver.library)
    name = solver.library.parent.name
    library = solver.library.name
    data = entry.files[library]
    garbled = dataclasses.replace(
        entry, files={**entry.files, library: data[:-1] + bytes([data[-1] ^ 1])}
    )
    with pytest.raises(UserError, match=r"does not verify: " + library):
        install_cache_entry(name, garbled, tmp_path / "cache")
    with pytest.raises(UserError, match=r"not a cache entry name: '../elsewhere'"):
        install_cache_entry("../elsewhere", entry, tmp_path / "cache")
    assert list((tmp_path / "cache").iterdir()) == []  # nothing left behind
    folder = install_cache_entry(name, entry, tmp_path / "cache")
    assert sorted(p.name for p in folder.iterdir()) == sorted([*entry.files, "manifest.json"])


def test_the_papers_figures_stand_only_beside_its_own_vehicle():
    """The paper's sea trials (summary) and its "new MPC" column (compare) describe its
    1440 kg vehicle: a campaign or comparison of another vehicle has no such column."""
    assert flies_the_paper_vehicle(load_scenario(TABLE3_CONFIG).vehicle)
    assert not flies_the_paper_vehicle(
        load_scenario(ROOT / "configs" / "bluerov2_docking.yaml").vehicle
    )
    rows = [{"controller": "qlpv_mpc", "trial": 0, "success": True}]
    other = summarise(rows, ["qlpv_mpc"], paper_reference=False)
    assert "paper_sea_trials" not in other
    assert "paper" not in summary_markdown(other)
    assert "paper sea trials" in summary_markdown(summarise(rows, ["qlpv_mpc"]))
    metrics = {"qlpv_mpc": {"success": True}}
    assert "paper new MPC" not in comparison_table(metrics, paper_reference=False)
    header = comparison_table(metrics).splitlines()[0]
    assert header == "| metric | qlpv_mpc | paper new MPC |"
