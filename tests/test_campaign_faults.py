"""A killed Dask worker's trials: flown again on another or a restarted worker, never
recorded as done without a result; a trial that still cannot finish is a lost row, the
command's exit status says so, and --resume flies it again (issue 37)."""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import distributed
import pytest

from uuv_casadi.campaign import runner
from uuv_casadi.campaign.command import TRIALS_LOST
from uuv_casadi.campaign.runner import TrialLog, completed_rows, finished_tasks, trial_columns
from uuv_casadi.campaign.suite import run_suite
from uuv_casadi.campaign.trials import (
    LOST,
    RESULT_FIELDS,
    is_lost,
    lost_fields,
    trial_parameters,
)
from uuv_casadi.cli import main
from uuv_casadi.scenario import load_scenario

from .test_campaign import _Cluster, _dask_command, _wait_for, _write_config


def _rows(path: Path) -> int:
    """The complete rows of a trials.csv or suite.csv (its header not counted)."""
    if not path.is_file():
        return 0
    return max(path.read_bytes().count(b"\n") - 1, 0)


def _short(data):  # pid trials of ~1 s: long enough to kill a worker mid-campaign
    data["simulation"]["duration_s"] = 120.0
    data["controllers"]["default"] = "pid"


def _columns(config: Path) -> list[str]:
    return trial_columns(load_scenario(config).settings.campaign)


class _Killer(threading.Thread):
    """Once `csv_path` holds `after` complete rows, SIGKILL one worker of this process's
    Dask client (`kill`: or call it instead), then note the workers' pids once the
    cluster has as many again (`restarted`; empty if none came back in `back_s`)."""

    def __init__(self, csv_path: Path, after: int = 1, kill=None, back_s: float = 30.0):
        super().__init__(daemon=True)
        self.csv_path, self.after, self.kill, self.back_s = csv_path, after, kill, back_s
        self.killed: int | None = None
        self.rows_at_kill = -1
        self.restarted: set[int] = set()
        self.error: BaseException | None = None

    def _pids(self, client) -> dict[str, int]:
        try:
            return client.run(os.getpid)
        except Exception:  # a worker gone or restarting while asked
            return {}

    def run(self) -> None:
        try:
            _wait_for(lambda: _rows(self.csv_path) >= self.after, 120, "a first trial")
            client = distributed.client.default_client()
            before = self._pids(client)
            self.killed = min(before.values())
            self.rows_at_kill = _rows(self.csv_path)
            (self.kill or (lambda: os.kill(self.killed, signal.SIGKILL)))()
            deadline = time.monotonic() + self.back_s
            while time.monotonic() < deadline:
                now = self._pids(client)
                if len(now) == len(before) and self.killed not in now.values():
                    self.restarted = set(now.values())
                    return
                time.sleep(0.1)
        except BaseException as exc:  # reported by the test
            self.error = exc


def _all_flown(rows: list[dict], trials: int, controller: str = "pid") -> None:
    assert sorted((r["controller"], r["trial"]) for r in rows) == [
        (controller, i) for i in range(trials)
    ]
    for row in rows:
        assert row["error"] is None, row["error"]  # a real result: no lost or cancelled row
        assert row["failure_cause"] == "not_docked" and row["simulated_s"] > 100


# --- what counts as done --------------------------------------------------------------------


def test_a_lost_row_is_not_done_and_a_trials_own_error_is():
    assert is_lost({"error": LOST + "3 attempts, FutureCancelledError: x"})
    # rows written before lost rows existed: Dask's errors for a task its cluster lost
    assert is_lost({"error": "FutureCancelledError: trial-pid-3-ab cancelled for reason: x"})
    assert is_lost({"error": "KilledWorker: Attempted to run task trial-pid-1 on 4 workers"})
    assert is_lost({"error": "CommClosedError: in <TCP (closed)>"})
    assert not is_lost({"error": "ControllerLost: the C runtime died"})  # the trial's own
    assert not is_lost({"error": "RuntimeError: lost: said by the trial"})
    assert not is_lost({"error": None}) and not is_lost({})
    fields = lost_fields("no worker in the\ncluster")
    assert set(fields) == set(RESULT_FIELDS) and fields["success"] is False
    assert fields["error"] == "lost: no worker in the cluster"
    rows = [
        {"trial": 0, "error": "lost: a"},
        {"trial": 1, "error": None},
        {"trial": 0, "error": "lost: b"},
        {"trial": 2, "error": "lost: c"},
        {"trial": 0, "error": None, "x": 1},  # the resume's row of trial 0
        {"trial": 0, "error": "lost: d"},
    ]
    done, lost = completed_rows(rows, lambda r: r["trial"])
    assert done == [{"trial": 0, "error": None, "x": 1}, {"trial": 1, "error": None}]
    assert lost == [{"trial": 2, "error": "lost: c"}]


# --- the task loop on an in-process cluster -------------------------------------------------


def _flaky(key: str, attempt: int) -> dict:
    if key == "always" or (key == "once" and attempt == 1):
        raise RuntimeError(f"attempt {attempt} of {key} died")
    if key == "killed":
        raise distributed.KilledWorker(f"trial-{key}", SimpleNamespace(address="tcp://w"), 3)
    return {"key": key, "attempt": attempt}


def test_finished_tasks_resubmits_a_lost_task_and_bounds_its_attempts():
    with distributed.Client(
        processes=False, n_workers=1, threads_per_worker=1, dashboard_address=":0"
    ) as client:
        submitted: list[tuple[str, int]] = []

        def submit(key: str, attempt: int):
            submitted.append((key, attempt))
            return client.submit(_flaky, key, attempt, pure=False)

        def lost(key: str, cause: str) -> dict:
            return {"key": key, **lost_fields(cause)}

        keys = ["ok", "once", "always", "killed"]
        with finished_tasks(client, keys, submit, lost, worker_wait_s=30) as finished:
            rows = dict(finished)
    assert rows["ok"] == {"key": "ok", "attempt": 1}
    assert rows["once"] == {"key": "once", "attempt": 2}  # flown again, then it finished
    assert rows["always"]["error"] == (
        f"lost: {runner.MAX_ATTEMPTS} attempts, RuntimeError: attempt 3 of always died"
    )
    assert rows["killed"]["error"].startswith("lost: 1 attempt, KilledWorker: ")  # Dask retried
    assert sorted(submitted) == sorted(
        [("ok", 1), ("once", 1), ("once", 2), ("killed", 1)]
        + [("always", a) for a in range(1, runner.MAX_ATTEMPTS + 1)]
    )


def test_finished_tasks_without_a_worker_ends_in_lost_rows_after_a_bounded_wait():
    with (
        distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=":0") as cluster,
        distributed.Client(cluster) as client,
    ):

        def submit(key: int, attempt: int):
            return client.submit(_flaky, str(key), attempt, pure=False)

        started = time.monotonic()
        with finished_tasks(
            client, [0, 1], submit, lambda k, c: {"k": k, **lost_fields(c)}, worker_wait_s=0.5
        ) as finished:
            rows = dict(finished)
        took = time.monotonic() - started
    assert [rows[k]["error"] for k in (0, 1)] == ["lost: no worker in the cluster for 0.5 s"] * 2
    assert 0.5 <= took < 5.0


# --- a worker really killed mid-campaign ----------------------------------------------------


def test_montecarlo_flies_the_killed_only_workers_trials_on_its_restarted_worker(tmp_path, capsys):
    """One LocalCluster worker, SIGKILLed after the first row (with --record all): its nanny
    restarts it, the lost shipment is scattered again, and every trial ends with a result
    flown on the new worker; exit 0."""
    config = _write_config(tmp_path, _short)
    out = tmp_path / "out"
    killer = _Killer(out / "trials.csv")
    killer.start()
    args = ["montecarlo", str(config), "--trials", "5", "--workers", "1", "--out", str(out)]
    code = main([*args, "--quiet", "--record", "all"])
    killer.join(60)
    captured = capsys.readouterr()
    assert killer.error is None and 1 <= killer.rows_at_kill < 5  # killed mid-campaign
    assert killer.restarted and killer.killed not in killer.restarted  # a new worker
    assert code == 0, captured.err
    rows = TrialLog(out / "trials.csv", _columns(config)).read()
    _all_flown(rows, 5)
    assert "Cancelled" not in (out / "trials.csv").read_text()
    assert sorted(p.name for p in (out / "logs").iterdir()) == [f"pid-{i}.mcap" for i in range(5)]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controllers"]["pid"]["trials"] == 5 and summary["lost_trials"] == {"pid": []}


def test_montecarlo_flies_the_trials_of_one_killed_worker_of_two(tmp_path):
    config = _write_config(tmp_path, _short)
    out = tmp_path / "out"
    killer = _Killer(out / "trials.csv")
    killer.start()
    summary = runner.run_campaign(config, 6, ["pid"], out, workers=2, progress=False)
    killer.join(60)
    assert killer.error is None and 1 <= killer.rows_at_kill < 6
    _all_flown(TrialLog(out / "trials.csv", _columns(config)).read(), 6)
    assert summary["controllers"]["pid"]["trials"] == 6 and summary["lost_trials"] == {"pid": []}


def test_suite_flies_the_killed_workers_flights_again(tmp_path):
    config = _write_config(tmp_path, _short, name="short.yaml")
    out = tmp_path / "suite"
    killer = _Killer(out / "suite.csv")
    killer.start()
    rows = run_suite([config], [0, 1, 2, 3], "pid", out, workers=1, progress=False)
    killer.join(60)
    assert killer.error is None and 1 <= killer.rows_at_kill < 4
    assert killer.restarted and killer.killed not in killer.restarted
    assert sorted(r["seed"] for r in rows) == [0, 1, 2, 3]
    for row in rows:
        assert row["error"] is None and row["failure_cause"] == "not_docked", row["error"]


def test_resume_flies_lost_rows_again_and_keeps_a_trials_own_error(tmp_path):
    """A trials.csv with a lost row (as this runner writes it), a FutureCancelledError row
    (as the runner before it wrote one), a trial's own error and a flown trial: --resume
    flies the first two again and only them."""
    config = _write_config(tmp_path, _short)
    campaign = load_scenario(config).settings.campaign
    out = tmp_path / "out"
    out.mkdir()
    log = TrialLog(out / "trials.csv", _columns(config))
    errors = [
        "lost: 3 attempts, KilledWorker: Attempted to run task trial-pid-0 on 4 workers",
        "FutureCancelledError: trial-pid-1-1a2b cancelled for reason: already forgotten.",
        "ControllerLost: the C runtime did not answer",
        None,
    ]
    with log.appender() as append:
        for index, error in enumerate(errors):
            fields = {f: None for f in RESULT_FIELDS} | {"success": False, "error": error}
            if error is None:
                fields.update(failure_cause="not_docked", simulated_s=120.0)
            append({"controller": "pid", **trial_parameters(campaign, index), **fields})
    before = log.path.read_text()
    summary = runner.run_campaign(config, 4, ["pid"], out, workers=1, resume=True, progress=False)
    text = log.path.read_text()
    assert text.startswith(before)  # appended, never rewritten
    rows = log.read()
    assert [(r["trial"], r["error"]) for r in rows[4:]] == [(0, None), (1, None)]
    assert summary["lost_trials"] == {"pid": []}
    pid = summary["controllers"]["pid"]
    assert (pid["trials"], pid["errors"]) == (3, 1)  # the trial's own error stays done


@pytest.mark.slow
def test_no_worker_left_ends_in_lost_trials_exit_4_and_resume_flies_them(
    tmp_path, capsys, monkeypatch
):
    """An external scheduler whose only worker (no nanny) is SIGKILLed after the first row:
    the trials left wait WORKER_WAIT_S for a worker, then are lost rows with their cause;
    the command exits 4 with one line saying how many; --resume with a new worker flies
    exactly those."""
    dask = _dask_command()
    config = _write_config(tmp_path, _short)
    out = tmp_path / "out"
    env = {**os.environ, "UUV_CASADI_BUILD_DIR": str(tmp_path / "solvers")}
    cluster = _Cluster(tmp_path, tmp_path, env)
    monkeypatch.setattr(runner, "WORKER_WAIT_S", 2.0)

    def worker(k: int):
        folder = tmp_path / f"w{k}"
        args = [*dask, "worker", address, "--no-nanny", "--nthreads", "1", "--no-dashboard"]
        args += ["--host", "127.0.0.1", "--local-directory", str(folder)]
        return cluster.start(args, f"worker-{k}.log")

    try:
        address = cluster.scheduler(dask)
        first = worker(0)
        with distributed.Client(address, timeout="30s") as client:
            client.wait_for_workers(1, timeout=60)
        killer = _Killer(out / "trials.csv", kill=lambda: os.killpg(first.pid, signal.SIGKILL))
        killer.start()
        args = ["montecarlo", str(config), "--trials", "5", "--scheduler", address]
        args += ["--out", str(out), "--quiet"]
        started = time.monotonic()
        code = main(args)
        took = time.monotonic() - started
        killer.join(60)
        err = capsys.readouterr().err.strip().splitlines()
        assert killer.error is None and 1 <= killer.rows_at_kill < 5
        assert not killer.restarted  # nothing came back
        rows = TrialLog(out / "trials.csv", _columns(config)).read()
        flown = [r["trial"] for r in rows if not is_lost(r)]
        lost = [r for r in rows if is_lost(r)]
        assert lost and len(flown) + len(lost) == 5 and took < 60
        for row in lost:
            assert row["error"].startswith("lost: no worker in the cluster for 2 s"), row
        assert code == TRIALS_LOST
        assert err == [
            f"montecarlo: {len(lost)} of 5 trials could not finish (their worker was lost; "
            f"causes in {out}/trials.csv); --resume flies them again"
        ]
        summary = json.loads((out / "summary.json").read_text())
        assert summary["lost_trials"] == {"pid": sorted(r["trial"] for r in lost)}

        worker(1)
        assert main([*args, "--resume"]) == 0, capsys.readouterr().err
        rows = TrialLog(out / "trials.csv", _columns(config)).read()
        assert sorted(r["trial"] for r in rows[5:]) == sorted(r["trial"] for r in lost)
        _all_flown(completed_rows(rows, lambda r: r["trial"])[0], 5)
        summary = json.loads((out / "summary.json").read_text())
        assert summary["controllers"]["pid"]["trials"] == 5 and summary["lost_trials"] == {
            "pid": []
        }
    finally:
        cluster.kill()
