"""`uuv-casadi suite`: the scenario suite flown on seeds, its table and its exit code; every
scenario of ``configs/scenarios/`` docks with qlpv_mpc (seed 0 here; the table in
docs/benchmarks.md is seeds 0-4, from the command)."""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys

import pytest

from uuv_casadi.campaign.command import seeds_arg
from uuv_casadi.campaign.suite import run_suite, suite_files, suite_table
from uuv_casadi.errors import UserError
from uuv_casadi.fieldlog.reader import read_inputs

from .conftest import PAPER, ROOT, scenario_variant

SUITE = ROOT / "configs" / "scenarios"


@pytest.mark.parametrize(
    ("text", "seeds"), [("0-4", [0, 1, 2, 3, 4]), ("7", [7]), ("0,3,5-6", [0, 3, 5, 6])]
)
def test_seeds_are_a_range_or_a_list(text, seeds):
    assert seeds_arg(text) == seeds


@pytest.mark.parametrize("text", ["4-0", "1,1", "", "-3", "a", "0-5000"])
def test_bad_seeds_are_rejected(text):
    with pytest.raises(argparse.ArgumentTypeError):
        seeds_arg(text)


def test_suite_files_expand_folders_and_reject_what_is_not_a_scenario(tmp_path):
    files = suite_files([SUITE])
    assert files == sorted(SUITE.glob("*.yaml")) and len(files) >= 8
    with pytest.raises(UserError, match=r"no scenario files"):
        suite_files([tmp_path])
    with pytest.raises(UserError, match=r"expected a scenario file or a folder"):
        suite_files([tmp_path / "missing.yaml"])
    with pytest.raises(UserError, match=r"given twice: far_behind"):
        suite_files([SUITE / "far_behind.yaml", SUITE])


def test_the_table_counts_docked_seeds_and_names_each_failure():
    def row(seed, success, time=None, x=None, cause=None):
        return {
            "scenario": "s", "title": "a title", "seed": seed, "success": success,
            "docking_time_s": time, "terminal_error_x_m": x, "terminal_error_y_m": x,
            "terminal_error_psi_deg": x, "nis_per_dof_mean": 1.0, "failure_cause": cause,
            "error": None,
        }  # fmt: skip

    rows = [row(0, True, 400.0, -0.02), row(1, True, 500.0, 0.01), row(2, False, cause="timeout")]
    header, cells = suite_table(rows)
    line = dict(zip(header, cells[0], strict=True))
    assert line["scenario"] == "s (a title)" and line["docked"] == "2/3"
    assert line["docking time [s]"] == "450.0 (400.0-500.0)"
    assert line["worst x [m]"] == "0.020"  # the docked flights' worst |error|
    assert line["failures"] == "seed 2: timeout"


@pytest.mark.slow
def test_suite_command_prints_the_table_and_exits_3_when_a_flight_fails(tmp_path):
    """Two scenarios, one seed: the paper's docks, a 20 s one cannot; exit code 3, both in
    the table and in suite.csv."""

    def short(data):
        data["simulation"]["duration_s"] = 20.0

    short_file = scenario_variant(tmp_path, short).rename(tmp_path / "too_short.yaml")
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "uuv_casadi.cli", "suite", str(PAPER), str(short_file),
         "--seeds", "0", "--out", str(out), "--quiet", "--workers", "2", "--record", "failed"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 3, proc.stderr
    assert "| paper_docking (paper_docking) | 1/1 |" in proc.stdout
    assert "| too_short (too_short) | 0/1 |" in proc.stdout
    assert "seed 0: not_docked" in proc.stdout and "1/2 flights docked" in proc.stdout
    with (out / "suite.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert sorted((r["scenario"], r["success"]) for r in rows) == [
        ("paper_docking", "True"),
        ("too_short", "False"),
    ]
    assert (out / "suite.md").read_text().startswith("| scenario | docked |")
    # --record failed: the failed flight's log, flown again on its worker, and only that one
    assert sorted(p.name for p in (out / "logs").iterdir()) == ["too_short-0.mcap"]
    inputs = read_inputs(out / "logs" / "too_short-0.mcap")
    assert not inputs.warnings and inputs.navigation[-1][0] == pytest.approx(20e9, abs=1e8)


@pytest.mark.slow
def test_every_suite_scenario_docks_with_qlpv_mpc(tmp_path):
    """The acceptance gate on seed 0 (each flight ~2-4 s): every scenario docks."""
    rows = run_suite([SUITE], [0], "qlpv_mpc", tmp_path, workers=2, progress=False)
    failed = {
        r["scenario"]: r.get("error") or r.get("failure_cause") for r in rows if not r["success"]
    }
    assert not failed
    assert len(rows) == len(suite_files([SUITE]))
