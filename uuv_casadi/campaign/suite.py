"""A scenario suite: every scenario file of a folder flown on several seeds, one table.

``uuv-casadi suite`` (default: ``configs/scenarios/``, seeds 0-4, the qlpv_mpc controller)
flies each (scenario, seed) as a Dask task, like a campaign's trials: each scenario is
resolved and its solvers compiled once here and shipped (`Shipment`). Written to the output
folder: ``suite.csv`` (one row per flight, streamed as flights finish) and ``suite.md``
(the table `suite_table` prints: per scenario, how many seeds docked, the docking times,
the worst terminal errors and the failures).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from uuv_casadi.campaign.runner import (
    Broadcast,
    TrialLog,
    check_record,
    dask_client,
    finished_tasks,
    save_log,
)
from uuv_casadi.campaign.shipment import Shipment, pack, unpack
from uuv_casadi.campaign.summary import Table, markdown_table
from uuv_casadi.campaign.trials import RESULT_FIELDS, error_fields, fly, lost_fields
from uuv_casadi.errors import UserError
from uuv_casadi.safe_files import output_folder
from uuv_casadi.scenario import load_scenario

SUITE_CSV = "suite.csv"
SUITE_MD = "suite.md"
COLUMNS = ("scenario", "title", "seed", "controller", *RESULT_FIELDS)


def suite_files(paths: Sequence[str | Path]) -> list[Path]:
    """The scenario files named: a folder stands for its ``*.yaml`` files, sorted."""
    files: list[Path] = []
    for path in map(Path, paths):
        if path.is_dir():
            found = sorted(path.glob("*.yaml"))
            if not found:
                raise UserError(f"{path}: no scenario files (*.yaml) in this folder")
            files += found
        elif path.is_file():
            files.append(path)
        else:
            raise UserError(f"{path}: expected a scenario file or a folder of them")
    stems = [f.stem for f in files]
    twice = sorted({s for s in stems if stems.count(s) > 1})
    if twice:
        raise UserError(f"scenario names must differ; given twice: {', '.join(twice)}")
    return files


def fly_scenario(
    shipment: Shipment, name: str, controller: str, seed: int, record: str | None = None
) -> dict[str, Any]:
    """One flight of a suite; never raises (an exception becomes the row's ``error``);
    `record` as for `trials.fly`."""
    row: dict[str, Any] = {"scenario": name, "seed": int(seed), "controller": controller}
    started = time.perf_counter()
    try:
        scenario = unpack(shipment)
        row["title"] = scenario.settings.title or name
        row.update(fly(scenario, controller, seed, record))
    except Exception as exc:  # recorded: one flight must not stop the suite
        row.update(error_fields(exc, time.perf_counter() - started))
    row.pop("trajectory", None)
    return row


def run_suite(
    paths: Sequence[str | Path],
    seeds: Sequence[int],
    controller: str,
    out_dir: str | Path,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    record: str | None = None,
    worker_wait_s: float | None = None,
) -> list[dict[str, Any]]:
    """Fly every scenario of `paths` on every seed with `controller`; returns the rows
    (sorted by scenario, then seed) and writes suite.csv and suite.md into `out_dir`. Every
    file is validated before anything flies. `record` ("failed" or "all"): those flights'
    MCAP logs in OUT/logs/<scenario>-<seed>.mcap. A flight whose worker dies is flown
    again as a campaign's trial is (`runner.finished_tasks`, `worker_wait_s`); one that
    still gives no result is a lost row (`trials.is_lost`)."""
    files = suite_files(paths)
    if not seeds:
        raise UserError("--seeds: expected at least one seed")
    if workers is not None and workers < 1:
        raise UserError(f"--workers: expected a positive number of workers, got {workers}")
    check_record(record)
    scenarios = {f.stem: load_scenario(f) for f in files}  # a malformed file fails here
    out = output_folder(out_dir)
    log = TrialLog(out / SUITE_CSV, COLUMNS)
    log.path.unlink(missing_ok=True)  # a suite is flown whole: no resume
    with dask_client(workers, scheduler) as client, log.appender() as append:
        shipped = {
            name: Broadcast(client, pack(scenario, [controller]))
            for name, scenario in scenarios.items()
        }

        def submit(key: tuple[str, int], attempt: int) -> Any:
            name, seed = key
            return client.submit(
                fly_scenario, shipped[name].future(), name, controller, seed, record,
                pure=False, retries=1,
            )  # fmt: skip

        def lost(key: tuple[str, int], cause: str) -> dict[str, Any]:
            return {"scenario": key[0], "seed": key[1], "controller": controller,
                    **lost_fields(cause)}  # fmt: skip

        keys = [(name, seed) for name in scenarios for seed in seeds]
        tasks = finished_tasks(client, keys, submit, lost, worker_wait_s)
        bar = tqdm(total=len(keys), unit="flight", desc="suite", disable=not progress)
        with tasks as finished, bar:
            for (name, seed), row in finished:
                save_log(row.pop("mcap", None), out / "logs" / f"{name}-{seed}.mcap")
                append(row)
                bar.update(1)
    order = list(scenarios)
    rows = sorted(log.read(), key=lambda r: (order.index(r["scenario"]), r["seed"]))
    for row in rows:  # titles from the files (the CSV reader would turn "1e3" into a number)
        row["title"] = scenarios[row["scenario"]].settings.title or row["scenario"]
    (out / SUITE_MD).write_text(markdown_table(suite_table(rows)) + "\n")
    return rows


def _span(values: list[float]) -> str:
    if not values:
        return "-"
    if len(values) == 1:
        return f"{values[0]:.1f}"
    return f"{np.median(values):.1f} ({min(values):.1f}-{max(values):.1f})"


def _worst(rows: list[dict[str, Any]], key: str, digits: int) -> str:
    values = [abs(r[key]) for r in rows if isinstance(r.get(key), int | float)]
    return f"{max(values):.{digits}f}" if values else "-"


def suite_table(rows: Sequence[dict[str, Any]]) -> Table:
    """One line per scenario: docked seeds, docking time median (min-max) [s], the worst
    (largest absolute) terminal x, y [m] and psi [deg] errors of the docked flights, the
    largest |roll| and |pitch| after the first 10 s of any flight [deg], the longest time any
    thruster's command is at a limit [s] and the largest share of its limit a thruster gave,
    of any flight, the median NIS per
    degree of freedom, and each failed seed with its cause."""
    header = [
        "scenario", "docked", "docking time [s]", "worst x [m]", "worst y [m]",
        "worst psi [deg]", "max roll [deg]", "max pitch [deg]", "at thrust limit [s]",
        "peak thrust/limit", "NIS/dof", "failures",
    ]  # fmt: skip
    cells = []
    for name in dict.fromkeys(r["scenario"] for r in rows):
        mine = [r for r in rows if r["scenario"] == name]
        docked = [r for r in mine if r.get("success") is True]
        failed = [
            f"seed {r['seed']}: {r.get('error') or r.get('failure_cause')}"
            for r in mine
            if r.get("success") is not True
        ]
        nis = [r["nis_per_dof_mean"] for r in mine if isinstance(r.get("nis_per_dof_mean"), float)]
        cells.append([
            f"{name} ({mine[0].get('title') or name})",
            f"{len(docked)}/{len(mine)}",
            _span([float(r["docking_time_s"]) for r in docked]),
            _worst(docked, "terminal_error_x_m", 3),
            _worst(docked, "terminal_error_y_m", 3),
            _worst(docked, "terminal_error_psi_deg", 2),
            _worst(mine, "max_roll_deg", 2),
            _worst(mine, "max_pitch_deg", 2),
            _worst(mine, "saturated_s", 1),
            _worst(mine, "peak_thrust_share", 2),
            f"{np.median(nis):.2f}" if nis else "-",
            "; ".join(failed) or "-",
        ])  # fmt: skip
    return header, cells
