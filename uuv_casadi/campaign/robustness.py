"""The robustness sweep: docking success and terminal errors against the model-error level.

At each level e, every coefficient of the selected groups is drawn per trial in
[1 - e, 1 + e] x nominal, each DOF (or thruster) on its own (the campaign's
``model_error``, `uuv_casadi.scenario.sampling.ModelErrorSampling`), on top of the
scenario's own campaign conditions (a scenario without a ``campaign:`` section flies its
own conditions, one mission seed per trial). e = 0 is the nominal plant (the groups left
out: the plant is the model), flown once and shared by every group's line. Every level
flies the same trials (the same seeds, the same uniforms u: a coefficient is 1 - e + 2 e u),
so the differences between levels come from the model error alone (common random numbers).

Each (group, level) is one campaign of the campaign runner (Dask, resume, lost trials) in
OUT/<group>/e<level>/ (OUT/nominal/ for e = 0), on one cluster for the whole sweep; then
OUT/robustness.csv and .md (per group and level: trials, docked, rate, Wilson 95 %
interval, median terminal errors of the docked trials), robustness.png and summary.html.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from uuv_casadi.campaign.dashboard import robustness_html
from uuv_casadi.campaign.figures import plot_robustness
from uuv_casadi.campaign.runner import RUNNABLE, dask_client, run_campaign
from uuv_casadi.campaign.summary import (
    ROBUSTNESS_COLUMNS,
    markdown_table,
    most_sensitive,
    robustness_row,
    robustness_table,
)
from uuv_casadi.errors import UserError
from uuv_casadi.safe_files import output_folder
from uuv_casadi.scenario import Scenario, load_scenario
from uuv_casadi.scenario.sampling import CampaignConfig, ModelErrorSampling

#: The groups a sweep may scale (multipliers; net buoyancy is an offset, not swept).
SWEEP_GROUPS = (
    "mass", "inertia", "added_mass", "linear_damping", "quadratic_damping",
    "thruster_efficiency",
)  # fmt: skip
#: What ``--groups all`` scales together: every hydrodynamic coefficient.
HYDRODYNAMIC = ("added_mass", "linear_damping", "quadratic_damping")
ALL = "all"
DEFAULT_LEVELS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5)
ROBUSTNESS_CSV, ROBUSTNESS_MD, ROBUSTNESS_PNG = "robustness.csv", "robustness.md", "robustness.png"
NOMINAL = "nominal"


def parse_levels(text: str) -> list[float]:
    """--levels: distinct error levels e in [0, 1), comma-separated, e.g. 0,0.1,0.2."""
    try:
        levels = [float(p) for p in text.split(",") if p.strip()]
    except ValueError:
        raise UserError(f"--levels: expected numbers separated by commas, got {text!r}") from None
    if not levels or len(set(levels)) != len(levels):
        raise UserError(f"--levels: expected distinct levels, e.g. 0,0.1,0.2, got {text!r}")
    for e in levels:
        if not (math.isfinite(e) and 0.0 <= e < 1.0):
            raise UserError(
                f"--levels: expected levels 0 <= e < 1 (a multiplier 1 - e > 0), got {e:g}"
            )
    return sorted(levels)


def parse_groups(text: str) -> list[tuple[str, tuple[str, ...]]]:
    """--groups: ``all`` (the hydrodynamic groups together) and/or groups one at a time;
    (label, the groups its levels scale) per line of the figure."""
    names = [p.strip() for p in text.split(",") if p.strip()]
    if not names or len(set(names)) != len(names):
        raise UserError(
            f"--groups: expected distinct names, e.g. all or added_mass,quadratic_damping: {text!r}"
        )
    lines = []
    for name in names:
        if name == ALL:
            lines.append((ALL, HYDRODYNAMIC))
        elif name in SWEEP_GROUPS:
            lines.append((name, (name,)))
        else:
            raise UserError(
                f"--groups: unknown group {name!r}; expected all or {', '.join(SWEEP_GROUPS)}"
            )
    return lines


def level_campaign(campaign: CampaignConfig, groups: Sequence[str], e: float) -> CampaignConfig:
    """The campaign of one level: `groups` drawn in [1 - e, 1 + e] (left out at e = 0), the
    campaign's other ``model_error`` groups as it states them."""
    errors = campaign.model_error or ModelErrorSampling()
    changes = {g: (None if e == 0 else (1.0 - e, 1.0 + e)) for g in groups}
    errors = dataclasses.replace(errors, **changes)
    return dataclasses.replace(campaign, model_error=None if errors.empty else errors)


def sweep_campaigns(
    campaign: CampaignConfig,
    lines: Sequence[tuple[str, tuple[str, ...]]],
    levels: Sequence[float],
) -> dict[str, CampaignConfig]:
    """Each cell's campaign by its folder (``nominal``, ``<label>/e<level>``): a group any
    line sweeps is first left out of the campaign's ``model_error``, so every line's e = 0
    is the same plant, flown once."""
    swept = tuple(dict.fromkeys(g for _, groups in lines for g in groups))
    base = level_campaign(campaign, swept, 0.0)
    cells: dict[str, CampaignConfig] = {}
    for label, scaled in lines:
        for e in levels:
            cells.setdefault(_folder(label, e), level_campaign(base, scaled, e))
    return cells


def _with_campaign(scenario: Scenario, campaign: CampaignConfig) -> Scenario:
    settings = dataclasses.replace(scenario.settings, campaign=campaign)
    return dataclasses.replace(scenario, settings=settings)


def _folder(label: str, e: float) -> str:
    return NOMINAL if e == 0 else f"{label}/e{e:g}"


def run_robustness(
    config_path: str | Path,
    levels: Sequence[float],
    trials: int | None,
    groups: str = ALL,
    controller: str | None = None,
    out_dir: str | Path | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: bool = True,
    seed: int | None = None,
    record: str | None = None,
) -> dict[str, Any]:
    """Run the sweep (module docstring) of the scenario at `config_path`; returns
    {"rows": robustness.csv's rows, "lost": lost trials, "out": the folder}."""
    config = Path(config_path).resolve()
    scenario = load_scenario(config)
    lines = parse_groups(groups)
    campaign = scenario.settings.campaign or CampaignConfig()
    if seed is not None:
        if seed < 0:
            raise UserError(f"--seed: expected a seed >= 0, got {seed}")
        campaign = dataclasses.replace(campaign, seed=seed)
    count = trials if trials is not None else campaign.total_trials
    if count is None or count < 1:
        raise UserError("--trials: expected a positive number of trials (the campaign gives none)")
    name = controller or scenario.settings.controllers.default.value
    if name not in RUNNABLE:
        raise UserError(
            f"--controller: unknown controller {name!r}; expected one of {', '.join(RUNNABLE)}"
        )
    if workers is not None and workers < 1:
        raise UserError(f"--workers: expected a positive number of workers, got {workers}")
    out = Path(out_dir) if out_dir is not None else Path("runs") / f"{config.stem}-robustness"
    output_folder(out)
    cells = {
        folder: _with_campaign(scenario, level)
        for folder, level in sweep_campaigns(campaign, lines, levels).items()
    }
    summaries: dict[str, dict[str, Any]] = {}
    with dask_client(workers, scheduler) as client:
        address = scheduler or client.scheduler.address
        for folder, level in cells.items():
            summaries[folder] = run_campaign(
                config, trials=count, controllers=[name], out_dir=out / folder,
                scheduler=address, resume=resume, progress=progress, record=record,
                scenario=level,
            )  # fmt: skip
    rows = [
        robustness_row(label, e, name, summaries[_folder(label, e)])
        for label, _ in lines
        for e in levels
    ]
    with (out / ROBUSTNESS_CSV).open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=ROBUSTNESS_COLUMNS)
        writer.writeheader()
        writer.writerows({k: _cell(r[k]) for k in ROBUSTNESS_COLUMNS} for r in rows)
    table = robustness_table(rows)
    note = most_sensitive(rows)
    text = f"Robustness of {name} on {config.name}: {count} trials per level, seed {campaign.seed}"
    (out / ROBUSTNESS_MD).write_text("\n".join([text, "", markdown_table(table), "", note]) + "\n")
    figures = plot_robustness(rows, out / ROBUSTNESS_PNG)
    per_level = {folder: sorted((out / folder).glob("*.png")) for folder in cells}
    (out / "summary.html").write_text(robustness_html(text, table, note, figures, per_level))
    lost = sum(len(v) for s in summaries.values() for v in s.get("lost_trials", {}).values())
    return {
        "rows": rows,
        "lost": lost,
        "out": out,
        "table": table,
        "note": note,
        "cells": len(cells) * count,
    }


def _cell(value: Any) -> Any:
    if value is None:
        return ""
    return f"{value:.10g}" if isinstance(value, float) else value
