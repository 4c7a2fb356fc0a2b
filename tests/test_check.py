"""`uuv-casadi check`: a scenario validated without running it, every setting shown, the
code defaults the paper scenario's except where marked scenario-specific."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import pytest

from uuv_casadi.config import from_mapping, load_yaml
from uuv_casadi.scenario import load_scenario
from uuv_casadi.scenario.resolved import SCENARIO_SPECIFIC
from uuv_casadi.scenario.settings import ScenarioFile

from .conftest import PAPER, scenario_variant


def _check(path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "uuv_casadi.cli", "check", str(path)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip


def _differing_defaults(settings, given, path="") -> set[str]:
    """Keys the file states whose code default differs from the file's value."""
    found: set[str] = set()
    for f in dataclasses.fields(settings):
        if not f.init or not isinstance(given, dict) or f.name not in given:
            continue
        value, key = getattr(settings, f.name), f"{path}{f.name}"
        if dataclasses.is_dataclass(value):
            found |= _differing_defaults(value, given[f.name], f"{key}.")
        elif isinstance(value, dict):
            for k, item in value.items():
                name = getattr(k, "value", k)
                if dataclasses.is_dataclass(item):
                    found |= _differing_defaults(item, given[f.name].get(name), f"{key}.{name}.")
        else:
            if f.default is not dataclasses.MISSING:
                default = f.default
            elif f.default_factory is not dataclasses.MISSING:
                default = f.default_factory()
            else:
                continue  # required: no default to differ
            if default != value:
                found.add(key)
    return found


def test_code_defaults_are_the_paper_scenarios_but_the_scenario_specific_keys():
    raw = load_yaml(PAPER)
    assert _differing_defaults(from_mapping(ScenarioFile, raw, str(PAPER)), raw) == set(
        SCENARIO_SPECIFIC
    )


def test_left_out_keys_resolve_to_the_paper_scenario(tmp_path):
    def drop(data):
        del data["estimator"]["process_noise_acc"], data["estimator"]["reacquire_after"]
        del data["mission"]["switch_xy_threshold_m"], data["sensors"]["navigation"]

    assert (
        load_scenario(scenario_variant(tmp_path, drop)).settings
        == load_scenario(scenario_variant(tmp_path / "..", lambda d: None)).settings
    )


def test_check_prints_every_setting_and_marks_the_defaults():
    proc = _check(PAPER)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    for section in ("mpc:", "simulation:", "sensors:", "estimator:", "mission:", "controllers:"):
        assert f"\n{section}" in out
    assert "      exact_substeps: 8  # default\n" in out  # left out of the paper file
    assert "      horizon: 60\n" in out  # stated
    assert "scenario-specific" not in proc.stderr
    assert "duration_s (1200 s) is shorter than mission.t_max_s (1500 s)" in proc.stderr


def test_check_flags_a_left_out_scenario_specific_key(tmp_path):
    path = scenario_variant(tmp_path, lambda d: d["mpc"]["phases"]["long"].pop("horizon"))
    proc = _check(path)
    assert proc.returncode == 0, proc.stderr
    assert "horizon: 30  # default; scenario-specific: state it (mpc.phases.long.horizon)" in (
        proc.stdout
    )
    assert "not the paper scenario's: mpc.phases.long.horizon" in proc.stderr


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d["sensors"]["optical"].update(outlier_size_m=-1.0), r"outlier_size_m"),
        (lambda d: d["estimator"].update(colour=1), r"estimator\.colour: unknown key"),
        (lambda d: d["mission"].update(min_confidence=1.5), r"mission\.min_confidence: .*\[0, 1\]"),
        (lambda d: d["mission"].update(switch_xy_threshold_m=0), r"switch_xy_threshold_m: .*> 0"),
        (lambda d: d["mission"].update(long_range_offset_m=-2), r"long_range_offset_m: .*>= 0"),
        (lambda d: d["sensors"]["usbl"].update(outages_s=[[50, 40]]), r"usbl\.outages_s"),
        (
            lambda d: d["mpc"]["phases"]["long"]["constraints"].update(depth_margin_m=-0.5),
            r"long\.constraints\.depth_margin_m: expected a margin >= 0",
        ),
    ],
)
def test_check_rejects_a_bad_file_in_one_line(tmp_path, edit, message):
    import re

    proc = _check(scenario_variant(tmp_path, edit))
    assert proc.returncode == 2 and proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and re.search(message, lines[0]), proc.stderr
