"""Campaign statistics: success rates with Wilson intervals, failure causes, error and
solve-time statistics per controller, and the same as a Markdown table.

Rows are the campaign's trial rows (`uuv_casadi.campaign.trials.run_trial`). A row with an
``error`` (the trial raised) is counted apart: success rates are over the trials that ran.
Terminal-error and docking-time statistics are over the successful trials (the terminal
error of a failed trial is where it stopped, not a docking accuracy).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from uuv_casadi.mission.state_machine import FailureCause
from uuv_casadi.plots.style import table_number

Z_95 = 1.959963984540054  # standard normal quantile 0.975
PAPER_SEA_TRIALS = (19, 20)  # docs/paper.md §9: 19 successes in 20 sea trials
TERMINAL = (("x_m", "terminal_error_x_m"), ("y_m", "terminal_error_y_m"))
TERMINAL_ALL = (*TERMINAL, ("psi_deg", "terminal_error_psi_deg"))


def wilson_interval(successes: int, trials: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval (lo, hi) of a binomial proportion; (0, 1) without trials.

    centre = (p + z^2 / 2n) / (1 + z^2 / n), half-width = z / (1 + z^2 / n) *
    sqrt(p (1 - p) / n + z^2 / 4n^2), p = successes / n (Wilson 1927).
    """
    if not 0 <= successes <= trials:
        raise ValueError(f"expected 0 <= successes <= trials, got {successes} of {trials}")
    if trials == 0:
        return 0.0, 1.0
    n, p, z2 = float(trials), successes / trials, z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def _stats(values: Iterable[Any]) -> dict[str, float | int | None]:
    """n, median, p95, max of the finite numbers in `values` (None when there are none)."""
    finite = np.array([float(v) for v in values if _is_number(v)], dtype=float)
    finite = finite[np.isfinite(finite)]
    if finite.size == 0:
        return {"n": 0, "median": None, "p95": None, "max": None}
    return {
        "n": int(finite.size),
        "median": float(np.median(finite)),
        "p95": float(np.percentile(finite, 95.0)),
        "max": float(finite.max()),
    }


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _controller_summary(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    errors = [r for r in rows if r.get("error")]
    ran = [r for r in rows if not r.get("error")]
    docked = [r for r in ran if r.get("success") is True]
    failed = [r for r in ran if r.get("success") is not True]
    lo, hi = wilson_interval(len(docked), len(ran))
    causes = Counter(str(r.get("failure_cause") or FailureCause.NOT_DOCKED) for r in failed)
    terminal = {unit: _stats(r.get(key) for r in docked) for unit, key in TERMINAL_ALL}
    terminal["xy_m"] = _stats(
        math.hypot(r["terminal_error_x_m"], r["terminal_error_y_m"])
        for r in docked
        if _is_number(r.get("terminal_error_x_m")) and _is_number(r.get("terminal_error_y_m"))
    )
    walls = [float(r["wall_time_s"]) for r in rows if _is_number(r.get("wall_time_s"))]
    return {
        "trials": len(ran),
        "successes": len(docked),
        "success_rate": len(docked) / len(ran) if ran else None,
        "wilson_95": [lo, hi],
        "failures_by_cause": dict(sorted(causes.items())),
        "failed_trials": sorted(int(r["trial"]) for r in failed),
        "errors": len(errors),
        "error_messages": dict(Counter(str(r["error"]) for r in errors).most_common(5)),
        "terminal_error": terminal,
        "docking_time_s": _stats(r.get("docking_time_s") for r in docked),
        "attitude_deg": {  # the largest |roll|, |pitch| after the first 10 s, per trial
            "roll": _stats(r.get("max_roll_deg") for r in ran),
            "pitch": _stats(r.get("max_pitch_deg") for r in ran),
        },
        "saturation": {  # per trial: time any thruster's command is at a limit, peak share
            "saturated_s": _stats(r.get("saturated_s") for r in ran),
            "peak_thrust_share": _stats(r.get("peak_thrust_share") for r in ran),
        },
        "solve_time_ms": {
            "median": _stats(r.get("solve_ms_median") for r in ran),
            "p99": _stats(r.get("solve_ms_p99") for r in ran),
        },
        "solver_failures": int(sum(r.get("solver_failures") or 0 for r in ran)),
        "estimator": {  # NIS of the accepted fixes, per trial (1 and 0.05 when consistent)
            "nis_per_dof_mean": _stats(r.get("nis_per_dof_mean") for r in ran),
            "nis_above_95": _stats(r.get("nis_above_95") for r in ran),
        },
        "wall_time_s": {
            "total": float(sum(walls)),
            "per_trial_median": float(np.median(walls)) if walls else None,
        },
    }


def _by_condition(rows: Sequence[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Successes / trials per current condition (named current sets only)."""
    table: dict[int, dict[str, Any]] = {}
    for r in rows:
        if r.get("error") or not _is_number(r.get("condition")):
            continue
        entry = table.setdefault(
            int(r["condition"]),
            {
                "direction_deg": r.get("current_direction_deg"),
                "speed_kn": r.get("current_speed_kn"),
                "trials": 0,
                "successes": 0,
            },
        )
        entry["trials"] += 1
        entry["successes"] += int(r.get("success") is True)
    return {str(k): table[k] for k in sorted(table)}


def summarise(
    rows: Sequence[dict[str, Any]],
    controllers: Sequence[str],
    meta: dict[str, Any] | None = None,
    paper_reference: bool = True,
) -> dict[str, Any]:
    """summary.json: per controller (in the given order) trials, successes, success rate and
    Wilson 95 % interval, failures by cause, terminal-error, docking-time, attitude,
    thruster-saturation and solve-time statistics, and successes per current condition;
    `meta` is copied under ``campaign``;
    the paper's sea trials beside them when `paper_reference` (a campaign of its vehicle)."""
    per = {name: [r for r in rows if r.get("controller") == name] for name in controllers}
    k, n = PAPER_SEA_TRIALS
    summary: dict[str, Any] = {
        "campaign": dict(meta or {}),
        "controllers": {name: _controller_summary(rs) for name, rs in per.items()},
        "by_condition": {name: _by_condition(rs) for name, rs in per.items()},
    }
    if paper_reference:
        summary["paper_sea_trials"] = {
            "trials": n,
            "successes": k,
            "success_rate": k / n,
            "wilson_95": list(wilson_interval(k, n)),
        }
    return summary


def _fmt(value: Any, digits: int = 3, decimals: int | None = None) -> str:
    """A cell's number at the precision it carries (`style.table_number`: written out,
    a time on the simulation's grid to `decimals`)."""
    return table_number(value, digits, decimals)


def _triple(stats: dict[str, Any], decimals: int | None = None) -> str:
    return " / ".join(_fmt(stats[k], decimals=decimals) for k in ("median", "p95", "max"))


def _rate(entry: dict[str, Any]) -> str:
    if not entry["trials"]:
        return "-"
    lo, hi = entry["wilson_95"]
    return f"{100 * entry['success_rate']:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]"


def _causes(entry: dict[str, Any]) -> str:
    return ", ".join(f"{k} {v}" for k, v in entry["failures_by_cause"].items()) or "-"


Table = tuple[list[str], list[list[str]]]  # (header, rows of cells)


def summary_tables(summary: dict[str, Any]) -> tuple[Table, Table | None]:
    """(the controllers side by side with the paper's sea trials, successes per current
    condition or None): the cells of summary.md and summary.html."""
    per = summary["controllers"]
    names = list(per)
    paper = summary.get("paper_sea_trials")
    rows: list[tuple[str, list[str], str]] = [
        ("trials", [str(per[c]["trials"]) for c in names], str(paper and paper["trials"])),
        ("successes", [str(per[c]["successes"]) for c in names], str(paper and paper["successes"])),
        ("success rate [Wilson 95 %]", [_rate(per[c]) for c in names], paper and _rate(paper)),
        ("failures by cause", [_causes(per[c]) for c in names], "misidentified light array 1"),
        ("errors (trial raised)", [str(per[c]["errors"]) for c in names], "-"),
    ]
    for unit, label in (
        ("x_m", "terminal error x [m]"),
        ("y_m", "terminal error y [m]"),
        ("psi_deg", "terminal error psi [deg]"),
    ):
        rows.append(
            (
                f"{label} median / p95 / max",
                [_triple(per[c]["terminal_error"][unit]) for c in names],
                "-",
            )
        )
    rows += [
        (
            "docking time [s] median / p95 / max",
            [_triple(per[c]["docking_time_s"], decimals=2) for c in names],
            "-",
        ),
        *(
            (
                f"max abs {axis} after 10 s [deg] median / p95 / max",
                [_triple(per[c]["attitude_deg"][axis]) for c in names],
                "-",
            )
            for axis in ("roll", "pitch")
        ),
        (
            "time at a thrust limit [s] median / p95 / max",
            [_triple(per[c]["saturation"]["saturated_s"], decimals=2) for c in names],
            "-",
        ),
        (
            "peak thrust / limit median / p95 / max",
            [_triple(per[c]["saturation"]["peak_thrust_share"]) for c in names],
            "-",
        ),
        (
            "solve time [ms] median / p99 (medians over trials)",
            [
                f"{_fmt(per[c]['solve_time_ms']['median']['median'])} / "
                f"{_fmt(per[c]['solve_time_ms']['p99']['median'])}"
                for c in names
            ],
            "-",
        ),
        (
            "estimator NIS per dof / share above 95 % bound (medians over trials)",
            [
                f"{_fmt(per[c]['estimator']['nis_per_dof_mean']['median'])} / "
                f"{_fmt(per[c]['estimator']['nis_above_95']['median'])}"
                for c in names
            ],
            "-",
        ),
        (
            "wall time per trial [s] (median)",
            [_fmt(per[c]["wall_time_s"]["per_trial_median"]) for c in names],
            "-",
        ),
    ]
    if paper is None:
        main: Table = (["", *names], [[a, *b] for a, b, _ in rows])
    else:
        main = (["", *names, "paper sea trials"], [[a, *b, c] for a, b, c in rows])
    conditions = summary.get("by_condition", {})
    keys = sorted({k for table in conditions.values() for k in table}, key=int)
    if not keys:
        return main, None
    by_condition: Table = (["condition", "direction [deg]", "speed [kn]", *names], [])
    for key in keys:
        first = next(t[key] for t in conditions.values() if key in t)
        cells = []
        for name in names:
            entry = conditions.get(name, {}).get(key)
            cells.append("-" if entry is None else f"{entry['successes']}/{entry['trials']}")
        where = [str(int(key) + 1), _fmt(first["direction_deg"], 4), _fmt(first["speed_kn"], 3)]
        by_condition[1].append([*where, *cells])
    return main, by_condition


CONDITION_NOTE = (
    "Successes per current condition (direction: the current flows towards it, "
    "clockwise from north):"
)


def _markdown(table: Table) -> list[str]:
    header, rows = table
    return [
        ("| " + " | ".join(header) + " |").replace("|  |", "| |", 1),
        "|" + " --- |" * len(header),
        *("| " + " | ".join(cells) + " |" for cells in rows),
    ]


def markdown_table(table: Table) -> str:
    """A table as Markdown (a header row, then one row per line)."""
    return "\n".join(_markdown(table))


def summary_markdown(summary: dict[str, Any]) -> str:
    """summary.md: the controllers side by side, then successes per current condition."""
    main, by_condition = summary_tables(summary)
    lines = _markdown(main)
    if by_condition is not None:
        lines += ["", CONDITION_NOTE, "", *_markdown(by_condition)]
    return "\n".join(lines) + "\n"


#: robustness.csv's columns (`robustness_row`); terminal errors over the docked trials.
ROBUSTNESS_COLUMNS = (
    "group", "level", "controller", "trials", "docked", "rate", "wilson_lo", "wilson_hi",
    "terminal_xy_m_median", "terminal_x_m_median", "terminal_y_m_median",
    "terminal_psi_deg_median", "failures_by_cause", "errors", "lost",
)  # fmt: skip


def robustness_row(
    group: str, level: float, controller: str, summary: dict[str, Any]
) -> dict[str, Any]:
    """One robustness.csv row: the campaign `summary` of `group` at error level `level`."""
    entry = summary["controllers"][controller]
    lo, hi = entry["wilson_95"]
    terminal = entry["terminal_error"]
    return {
        "group": group,
        "level": float(level),
        "controller": controller,
        "trials": entry["trials"],
        "docked": entry["successes"],
        "rate": entry["success_rate"],
        "wilson_lo": lo,
        "wilson_hi": hi,
        "terminal_xy_m_median": terminal["xy_m"]["median"],
        "terminal_x_m_median": terminal["x_m"]["median"],
        "terminal_y_m_median": terminal["y_m"]["median"],
        "terminal_psi_deg_median": terminal["psi_deg"]["median"],
        "failures_by_cause": _causes(entry),
        "errors": entry["errors"],
        "lost": len(summary.get("lost_trials", {}).get(controller, [])),
    }


def robustness_table(rows: Sequence[dict[str, Any]]) -> Table:
    """robustness.md's and summary.html's table: one line per (group, level)."""
    header = [
        "group", "e", "trials", "docked", "rate [Wilson 95 %]", "median xy error [m]",
        "median x / y [m]", "median psi [deg]", "failures by cause", "errors / lost",
    ]  # fmt: skip
    cells = []
    for r in rows:
        rate = "-"
        if r["trials"]:
            rate = (
                f"{100 * r['rate']:.1f} % [{100 * r['wilson_lo']:.1f}, {100 * r['wilson_hi']:.1f}]"
            )
        cells.append(
            [
                "nominal" if r["level"] == 0 else str(r["group"]),
                f"{r['level']:g}",
                str(r["trials"]),
                str(r["docked"]),
                rate,
                _fmt(r["terminal_xy_m_median"]),
                f"{_fmt(r['terminal_x_m_median'])} / {_fmt(r['terminal_y_m_median'])}",
                _fmt(r["terminal_psi_deg_median"]),
                str(r["failures_by_cause"]),
                f"{r['errors']} / {r['lost']}",
            ]
        )
    return header, cells


def most_sensitive(rows: Sequence[dict[str, Any]]) -> str:
    """One line: at the largest level, the line with the lowest success rate (ties: the
    larger median terminal error) and, of several groups swept one at a time, the lowest
    of them, against the nominal rate."""
    flown = [r for r in rows if r["trials"]]
    if not flown:
        return "No trial flew."
    top = max(r["level"] for r in flown)
    nominal = next((r for r in flown if r["level"] == 0), None)
    base = "" if nominal is None else f" (nominal {100 * nominal['rate']:.1f} %)"
    at_top = [r for r in flown if r["level"] == top and top > 0]
    if not at_top:
        return f"Only the nominal plant flew{base}."

    def key(r: dict[str, Any]) -> tuple[float, float]:
        error = r["terminal_xy_m_median"]
        return r["rate"], -(error if error is not None else math.inf)

    def said(r: dict[str, Any]) -> str:
        lo, hi = 100 * r["wilson_lo"], 100 * r["wilson_hi"]
        return f"{r['group']} ({100 * r['rate']:.1f} % docked [{lo:.1f}, {hi:.1f}])"

    worst = min(at_top, key=key)
    text = f"At e = {top:g} the lowest success rate: {said(worst)}{base}"
    singles = [r for r in at_top if r["group"] != "all"]
    if len(singles) > 1 and worst["group"] == "all":
        text += f"; of the groups one at a time, {said(min(singles, key=key))}"
    return text + "."
