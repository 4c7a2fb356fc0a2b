"""Run a campaign on Dask, streaming one row per trial to ``trials.csv``, then summarise.

Written to the output folder:
- campaign.json: the campaign's fingerprint (a resume must match it) and settings;
- trials.csv: one row per (controller, trial), appended and fsync'ed as each trial
  finishes, so a killed worker, a killed campaign or Ctrl-C loses at most the trials in
  flight; a trial whose worker died is submitted again, and one that still gives no result
  is a lost row (``error`` "lost: ..."); ``resume=True`` runs only the (controller, trial)
  pairs not completed in it (a trial's own error counts as done, a lost row does not);
- failed/<controller>-<trial>.json: the trajectory of each failed trial;
- summary.json, summary.md and the figures of `uuv_casadi.campaign.figures`;
- summary.html (tables and figures on one self-contained page) and, with pyarrow
  installed, trials.parquet (`uuv_casadi.campaign.dashboard`).

Scheduling: a `distributed.LocalCluster` of single-threaded worker processes (one per core
by default), or an existing scheduler by address. Workers need no shared file system: the
MPC solvers are compiled once, here, before anything is submitted, and a `Shipment` (the
resolved scenario as data and the compiled solver libraries as bytes) goes to the workers
once; a task names only the trial index and the controller. Each worker installs the
solvers into its own cache ($UUV_CASADI_BUILD_DIR, or its default) and never reads the
config, the model files or this process's cache.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import enum
import json
import logging
import math
import os
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, TypeVar

from tqdm import tqdm

from uuv_casadi.campaign.dashboard import (
    SUMMARY_HTML,
    TRIALS_PARQUET,
    summary_html,
    write_parquet,
)
from uuv_casadi.campaign.figures import (
    plot_failed_trajectories,
    plot_polar,
    plot_terminal_histograms,
)
from uuv_casadi.campaign.shipment import pack
from uuv_casadi.campaign.summary import summarise, summary_markdown
from uuv_casadi.campaign.trials import (
    RESULT_FIELDS,
    is_lost,
    lost_fields,
    run_trial,
    trial_parameters,
)
from uuv_casadi.codegen.cache import content_key
from uuv_casadi.controller.interface import ControllerKind
from uuv_casadi.errors import UserError
from uuv_casadi.fieldlog.recorder import require_mcap
from uuv_casadi.safe_files import output_folder
from uuv_casadi.scenario import Scenario, load_scenario
from uuv_casadi.scenario.resolved import flies_the_paper_vehicle
from uuv_casadi.scenario.sampling import CampaignConfig

RUNNABLE = tuple(k.value for k in ControllerKind if k is not ControllerKind.NMPC)
TRIALS_CSV = "trials.csv"


def trial_columns(campaign: CampaignConfig) -> list[str]:
    """The trials.csv header: trial, controller, the varied parameters, the results."""
    params = [k for k in trial_parameters(campaign, 0) if k != "trial"]
    return ["trial", "controller", *params, *RESULT_FIELDS]


def _cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.10g}"
    return value


def _parse(text: str) -> Any:
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            continue
    return text


class TrialLog:
    """trials.csv: append a row durably (flush + fsync), read the rows back typed."""

    def __init__(self, path: Path, columns: Sequence[str]) -> None:
        self.path = path
        self.columns = list(columns)

    def read(self) -> list[dict[str, Any]]:
        """The complete rows on disk (a partly written last line is dropped from the file)."""
        if not self.path.is_file():
            return []
        self._drop_partial_line()
        with self.path.open(newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None:
                return []
            if header != self.columns:
                raise UserError(
                    f"{self.path}: its columns differ from this campaign's (another campaign "
                    "section wrote it); choose another --out"
                )
            return [
                {k: _parse(v) for k, v in zip(header, line, strict=True)}
                for line in reader
                if len(line) == len(header)
            ]

    def _drop_partial_line(self) -> None:
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            with self.path.open("r+b") as f:
                f.truncate(data.rfind(b"\n") + 1)

    @contextlib.contextmanager
    def appender(self) -> Iterator[Any]:
        """A function appending one row dict; the header is written to a new file."""
        new = not self.path.is_file() or self.path.stat().st_size == 0
        with self.path.open("a", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=self.columns, extrasaction="ignore")
            if new:
                writer.writeheader()

            def append(row: dict[str, Any]) -> None:
                writer.writerow({k: _cell(row.get(k)) for k in self.columns})
                f.flush()
                os.fsync(f.fileno())

            yield append


def _fingerprint(scenario: Scenario, campaign: CampaignConfig) -> str:
    """Hash of everything a trial's result depends on (the trial count excluded)."""
    counted = dataclasses.replace(campaign, trials=None, trials_per_condition=None)
    settings = dataclasses.replace(scenario.settings, campaign=counted)
    return content_key(settings, scenario.vehicle, scenario.mothership)


def _enum_value(value: Any) -> Any:
    """An enum's value in campaign.json (e.g. a thruster failure's kind)."""
    if isinstance(value, enum.Enum):
        return value.value
    raise TypeError(f"{type(value).__name__} is not JSON serializable")


def _check_fingerprint(out_dir: Path, config: Path, fingerprint: str, resume: bool) -> None:
    meta_path = out_dir / "campaign.json"
    if resume and meta_path.is_file():
        try:
            recorded = json.loads(meta_path.read_text()).get("fingerprint")
        except (OSError, ValueError, AttributeError):
            recorded = None
        if recorded != fingerprint:
            raise UserError(
                f"{meta_path}: that campaign differs from {config} (another scenario, campaign "
                "section or seed); resume with the same ones or choose another --out"
            )
    elif not resume and (out_dir / TRIALS_CSV).is_file():
        raise UserError(
            f"{out_dir / TRIALS_CSV} exists; pass --resume to complete that campaign "
            "or choose another --out"
        )


@contextlib.contextmanager
def dask_client(workers: int | None, scheduler: str | None) -> Iterator[Any]:
    """A client of the scheduler at `scheduler`, or of a LocalCluster of `workers`
    single-threaded processes (default: one per core), closed on exit."""
    import distributed

    if scheduler:
        try:
            client = distributed.Client(scheduler, timeout="20s")
        except (OSError, TimeoutError, ValueError) as exc:  # refused, timed out, malformed
            raise UserError(f"--scheduler: cannot connect to {scheduler} ({exc})") from None
        try:
            yield client
        finally:
            client.close()
        return
    cluster = distributed.LocalCluster(
        n_workers=workers or os.cpu_count() or 1,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",  # a free port: campaigns may run side by side
        silence_logs=logging.ERROR,
    )
    client = distributed.Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


K = TypeVar("K")

#: Submissions a task gets in all: the first, then one more each time its worker died and
#: Dask could not rerun it, or the cluster lost the data it was shipped.
MAX_ATTEMPTS = 3
#: Longest time tasks wait while the cluster has no worker at all [s]; then they are lost.
WORKER_WAIT_S = 60.0
_POLL_S = 0.05  # the wait between looks at finished tasks when none has finished [s]
_WORKER_CHECK_S = 0.5  # the shortest time between two asks for the cluster's workers [s]
_SCATTER_WAIT_S = 10.0  # how long a scatter waits for a worker before it gives up [s]


class Broadcast:
    """Data scattered to every worker when a task first needs it, and again once the cluster
    has lost it (its only copy was on a worker that died), so a resubmitted task finds it."""

    def __init__(self, client: Any, data: Any) -> None:
        self._client, self._data = client, data
        self._future: Any = None

    def future(self) -> Any:
        """The scattered data's future, scattered (again) if there is none or it is lost;
        raises TimeoutError when no worker takes it within `_SCATTER_WAIT_S`."""
        if self._future is None or self._future.status != "finished":
            self._future = self._client.scatter(
                self._data, broadcast=True, hash=False, timeout=_SCATTER_WAIT_S
            )
        return self._future


def _cause(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}"


@contextlib.contextmanager
def finished_tasks(
    client: Any,
    keys: Sequence[K],
    submit: Callable[[K, int], Any],
    lost: Callable[[K, str], dict[str, Any]],
    worker_wait_s: float | None = None,
) -> Iterator[Iterator[tuple[K, dict[str, Any]]]]:
    """The (key, row) of each task as it finishes; every key is submitted on entry.

    `submit(key, attempt)` submits `key`'s task (attempt 1, 2, ...) and returns its future
    (an OSError or TimeoutError, e.g. no worker to scatter its data to: it waits and is
    submitted again once a worker is there). A task that gives no row (its future cancelled
    or erred: its worker died and Dask could not rerun it, its shipped data was lost, its
    result did not arrive) is submitted again, up to `MAX_ATTEMPTS` in all (once a worker
    is there to take it); after that, after a `KilledWorker` (Dask already ran it on several
    workers that all died), or once the cluster has had no worker for `worker_wait_s`
    (default `WORKER_WAIT_S`) seconds, its row is `lost(key, cause)`. The tasks still
    pending on exit are cancelled.
    """
    import distributed

    wait_s = WORKER_WAIT_S if worker_wait_s is None else worker_wait_s
    pending: dict[Any, K] = {}
    attempts: dict[K, int] = {}
    causes: dict[K, str] = {}
    waiting: list[K] = []  # to resubmit once a worker is there
    finished = distributed.as_completed()
    checked = {"at": -math.inf, "workers": 0}

    def workers_now() -> int:
        now = time.monotonic()
        if now - checked["at"] >= _WORKER_CHECK_S:
            try:
                checked["workers"] = len(client.nthreads())
            except (OSError, TimeoutError):  # the scheduler is gone: no worker either
                checked["workers"] = 0
            checked["at"] = now
        return checked["workers"]

    def start(keys: Sequence[K]) -> None:
        """Submit `keys`; those that cannot be (no worker yet) wait in `waiting`."""
        for i, key in enumerate(keys):
            try:
                future = submit(key, attempts.get(key, 0) + 1)
            except (OSError, TimeoutError) as exc:  # the rest would wait as long
                causes.setdefault(key, _cause(exc))
                waiting.extend(keys[i:])
                return
            attempts[key] = attempts.get(key, 0) + 1
            pending[future] = key
            finished.add(future)

    def outcome(future: Any) -> tuple[K, dict[str, Any] | None]:
        key = pending.pop(future)
        try:
            row = future.result()
        except Exception as exc:  # the task, not the trial, failed: its row never came
            causes[key] = _cause(exc)
            if attempts[key] < MAX_ATTEMPTS and not isinstance(exc, distributed.KilledWorker):
                waiting.append(key)
                return key, None
            tries = "1 attempt" if attempts[key] == 1 else f"{attempts[key]} attempts"
            return key, lost(key, f"{tries}, {causes[key]}")
        finally:
            future.release()
        return key, row

    def rows() -> Iterator[tuple[K, dict[str, Any]]]:
        idle_since: float | None = None
        while pending or waiting:
            batch = finished.next_batch(block=False)
            for future in batch:
                key, row = outcome(future)
                if row is not None:
                    yield key, row
            if waiting and workers_now() > 0:
                again = list(waiting)
                waiting.clear()
                start(again)
            if batch:
                idle_since = None
                continue
            if workers_now() > 0:
                idle_since = None
            elif idle_since is None:
                idle_since = time.monotonic()
            elif time.monotonic() - idle_since > wait_s:
                gone = f"no worker in the cluster for {wait_s:g} s"
                client.cancel(list(pending))
                for key in [*pending.values(), *waiting]:
                    cause = f"{gone} (after {causes[key]})" if key in causes else gone
                    yield key, lost(key, cause)
                pending.clear()
                waiting.clear()
                return
            time.sleep(_POLL_S)

    start(list(keys))
    try:
        yield rows()
    finally:
        if pending:
            client.cancel(list(pending))


def completed_rows(
    rows: Sequence[dict[str, Any]], key: Callable[[dict[str, Any]], Any]
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """(the completed rows, the lost ones) of a log that may hold several rows of one
    `key(row)`: a resume appends a lost trial's new row after the old one. Per key, a
    completed row wins over a lost one (the first completed, which a resume never redoes),
    else the last lost row stands; the rows keep their order in the log."""
    chosen: dict[Any, dict[str, Any]] = {}
    for row in rows:
        k = key(row)
        if k not in chosen or is_lost(chosen[k]):
            chosen[k] = row
    kept = list(chosen.values())
    return [r for r in kept if not is_lost(r)], [r for r in kept if is_lost(r)]


def _trial_key(row: dict[str, Any]) -> tuple[str, int]:
    return row["controller"], row["trial"]


def _lost_row(campaign: CampaignConfig, name: str, index: int, cause: str) -> dict:
    row: dict[str, Any] = {"controller": name, **trial_parameters(campaign, index)}
    return {**row, **lost_fields(cause)}


def _postfix(counts: dict[str, list[int]]) -> str:
    parts = []
    for name, (k, n) in counts.items():
        parts.append(f"{name} {k}/{n}" + (f" {100 * k / n:.1f}%" if n else ""))
    return ", ".join(parts)


def run_campaign(
    config_path: str | Path,
    trials: int | None = None,
    controllers: Sequence[str] | None = None,
    out_dir: str | Path | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: bool = True,
    seed: int | None = None,
    on_submitted: Callable[[], None] | None = None,
    record: str | None = None,
    worker_wait_s: float | None = None,
    scenario: Scenario | None = None,
) -> dict[str, Any]:
    """Run (or, with `resume`, complete) the campaign of the scenario at `config_path`
    (`scenario`: that file already loaded and changed, e.g. a robustness sweep's level).

    trials: trial count (default: the campaign section's). controllers: names (default: the
    scenario's default controller); every controller flies the same trials. out_dir:
    default runs/<config stem>-montecarlo. workers: LocalCluster size (default: one per
    core); scheduler: address of an existing Dask scheduler instead. seed: overrides the
    campaign seed. `on_submitted` is called once every pending trial is submitted (from
    then on nothing reads the config, the model files or the solver cache). `record`
    ("failed" or "all"): each such trial's MCAP log, shipped back from its worker, in
    OUT/logs/<controller>-<trial>.mcap. A trial whose worker dies is submitted again
    (`finished_tasks`: at most `MAX_ATTEMPTS` in all, waiting at most `worker_wait_s`,
    default `WORKER_WAIT_S`, for a worker when the cluster has none); one that still gives
    no result is a lost row (`trials.is_lost`), not done: a resume flies it again. Returns
    summary.json's content: the completed trials' statistics, and ``lost_trials`` (per
    controller, the indices of the lost ones).
    """
    config = Path(config_path).resolve()
    if scenario is None:
        scenario = load_scenario(config)  # a malformed file fails here, before anything runs
    campaign = scenario.settings.campaign
    if campaign is None:
        raise UserError(f"{config_path}: no campaign: section (see configs/montecarlo_table3.yaml)")
    if seed is not None:
        if seed < 0:
            raise UserError(f"--seed: expected a seed >= 0, got {seed}")
        campaign = dataclasses.replace(campaign, seed=seed)
    count = trials if trials is not None else campaign.total_trials
    if count is None:
        raise UserError(
            "--trials: required (the campaign section gives neither trials nor "
            "trials_per_condition)"
        )
    if count < 1:
        raise UserError(f"--trials: expected a positive number of trials, got {count}")
    if workers is not None and workers < 1:
        raise UserError(f"--workers: expected a positive number of workers, got {workers}")
    check_record(record)
    names = list(controllers or [scenario.settings.controllers.default.value])
    for name in names:
        if name not in RUNNABLE:
            raise UserError(
                f"--controller: unknown controller {name!r}; expected one of {', '.join(RUNNABLE)}"
            )
    if len(set(names)) != len(names):
        raise UserError(f"--controllers: a controller is named twice in {','.join(names)}")
    out = Path(out_dir) if out_dir is not None else Path("runs") / f"{config.stem}-montecarlo"
    fingerprint = _fingerprint(scenario, campaign)
    _check_fingerprint(out, config, fingerprint, resume)
    output_folder(out)
    meta = {
        "config": str(config),
        "fingerprint": fingerprint,
        "seed": campaign.seed,
        "trials": count,
        "controllers": names,
        "campaign": json.loads(json.dumps(dataclasses.asdict(campaign), default=_enum_value)),
    }
    (out / "campaign.json").write_text(json.dumps(meta, indent=2) + "\n")
    log = TrialLog(out / TRIALS_CSV, trial_columns(campaign))
    done = {(r["controller"], r["trial"]) for r in completed_rows(log.read(), _trial_key)[0]}
    pending = [(n, i) for i in range(count) for n in names if (n, i) not in done]
    if pending:
        scenario = dataclasses.replace(
            scenario, settings=dataclasses.replace(scenario.settings, campaign=campaign)
        )
        _run_pending(
            scenario, pending, log, out, workers, scheduler, progress, count, on_submitted,
            record, worker_wait_s,
        )  # fmt: skip
    mine = [r for r in log.read() if r["controller"] in names and 0 <= r["trial"] < count]
    rows, lost = completed_rows(mine, _trial_key)
    summary = summarise(rows, names, meta, flies_the_paper_vehicle(scenario.vehicle))
    summary["lost_trials"] = {
        n: sorted(r["trial"] for r in lost if r["controller"] == n) for n in names
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
    (out / "summary.md").write_text(summary_markdown(summary))
    figures = [
        *plot_polar(rows, names, out),
        *plot_terminal_histograms(rows, names, out),
        *plot_failed_trajectories(_failed_trajectories(out, rows, names), out),
    ]
    (out / SUMMARY_HTML).write_text(summary_html(summary, figures))
    write_parquet(rows, log.columns, out / TRIALS_PARQUET)
    return summary


def _run_pending(
    scenario: Scenario,
    pending: list[tuple[str, int]],
    log: TrialLog,
    out: Path,
    workers: int | None,
    scheduler: str | None,
    progress: bool,
    count: int,
    on_submitted: Callable[[], None] | None,
    record: str | None = None,
    worker_wait_s: float | None = None,
) -> None:
    campaign = scenario.settings.campaign
    assert campaign is not None
    counts = {n: [0, 0] for n in dict.fromkeys(n for n, _ in pending)}
    for r in completed_rows(log.read(), _trial_key)[0]:
        if r["controller"] in counts and 0 <= r["trial"] < count and not r.get("error"):
            counts[r["controller"]][0] += int(r.get("success") is True)
            counts[r["controller"]][1] += 1
    failed_dir = out / "failed"
    token = uuid.uuid4().hex[:8]
    done_before = len(counts) * count - len(pending)
    with dask_client(workers, scheduler) as client, log.appender() as append:
        # connected first: a bad address fails fast
        shipped = Broadcast(client, pack(scenario, list(counts)))

        def submit(key: tuple[str, int], attempt: int) -> Any:
            name, index = key
            return client.submit(
                run_trial, shipped.future(), index, name, None, record,
                key=f"trial-{name}-{index}-{token}-{attempt}", pure=False, retries=1,
            )  # fmt: skip

        def lost(key: tuple[str, int], cause: str) -> dict[str, Any]:
            return _lost_row(campaign, *key, cause)

        with finished_tasks(client, pending, submit, lost, worker_wait_s) as finished:
            if on_submitted is not None:
                on_submitted()
            bar = tqdm(
                total=len(counts) * count, initial=done_before, unit="trial", desc="montecarlo",
                disable=not progress, dynamic_ncols=True,
            )  # fmt: skip
            with bar:
                for (name, index), row in finished:
                    trajectory = row.pop("trajectory", None)
                    save_log(row.pop("mcap", None), out / "logs" / f"{name}-{index}.mcap")
                    append(row)
                    if trajectory is not None:
                        failed_dir.mkdir(exist_ok=True)
                        path = failed_dir / f"{name}-{index}.json"
                        trial = {"trial": index, "controller": name, **trajectory}
                        path.write_text(json.dumps(trial))
                    if not row.get("error"):
                        counts[name][0] += int(row.get("success") is True)
                        counts[name][1] += 1
                    bar.set_postfix_str(_postfix(counts), refresh=False)
                    bar.update(1)


def check_record(record: str | None) -> None:
    """A --record value: None, "failed" or "all"; "failed"/"all" need the `[mcap]` extra."""
    if record is None:
        return
    if record not in ("failed", "all"):
        raise UserError(f"--record: expected failed or all, got {record!r}")
    require_mcap()


def save_log(data: bytes | None, path: Path) -> None:
    """A flight's MCAP log, as its worker shipped it, at `path` (nothing without one)."""
    if data is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)


def _failed_trajectories(
    out: Path, rows: Sequence[dict[str, Any]], names: Sequence[str]
) -> dict[str, list[tuple[int, dict[str, list[float]]]]]:
    found: dict[str, list[tuple[int, dict[str, list[float]]]]] = {n: [] for n in names}
    for r in rows:
        if r.get("success") is True or r.get("error"):
            continue
        path = out / "failed" / f"{r['controller']}-{r['trial']}.json"
        try:
            found[r["controller"]].append((int(r["trial"]), json.loads(path.read_text())))
        except (OSError, ValueError):
            continue
    return found
