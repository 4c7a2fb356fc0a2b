"""Scenario files laid over a base (``base:``): what they change, what they keep, and the
errors of a broken chain; every scenario of the suite in ``configs/scenarios/`` loads."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from uuv_casadi.errors import ConfigError
from uuv_casadi.model.mothership_motion import MotionKind
from uuv_casadi.scenario import load_scenario

from .conftest import PAPER

SCENARIOS = sorted((Path(__file__).parents[1] / "configs" / "scenarios").glob("*.yaml"))


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_scenario_over_a_base_changes_only_what_it_states(tmp_path):
    """A file in another folder over the paper scenario: the stated keys change (nested
    mappings merged key by key), every other setting equals the paper's, and the model
    files still resolve from the base's folder."""
    child = _write(
        tmp_path / "elsewhere" / "child.yaml",
        f"base: {PAPER}\n"
        "title: a deeper start\n"
        "simulation:\n  uuv_start: {position_m: [1.0, 2.0, 9.0]}\n"
        "sensors:\n  usbl: {dropout_prob: 0.3}\n",
    )
    paper, layered = load_scenario(PAPER), load_scenario(child)
    assert layered.vehicle_path == paper.vehicle_path
    assert layered.vehicle == paper.vehicle and layered.mothership == paper.mothership
    ours, theirs = layered.settings, paper.settings
    assert ours.simulation.uuv_start.position_m == (1.0, 2.0, 9.0)
    assert ours.simulation.uuv_start.heading_deg == theirs.simulation.uuv_start.heading_deg
    assert ours.sensors.usbl.dropout_prob == 0.3
    assert ours.sensors.usbl.noise_per_m == theirs.sensors.usbl.noise_per_m  # kept
    assert ours.title == "a deeper start"
    restored = dataclasses.replace(
        ours,
        title=theirs.title,
        vehicle=theirs.vehicle,  # the same file, by another relative path (asserted above)
        mothership=theirs.mothership,
        simulation=dataclasses.replace(ours.simulation, uuv_start=theirs.simulation.uuv_start),
        sensors=dataclasses.replace(ours.sensors, usbl=theirs.sensors.usbl),
    )
    assert restored == theirs


def test_null_removes_a_block_of_the_base_and_bases_chain(tmp_path):
    middle = _write(
        tmp_path / "a" / "middle.yaml",
        f"base: {PAPER}\nsimulation:\n  mothership_motion:\n    kind: drifting\n"
        "    prescribed: null\n    drifting: {speed_m_s: 0.2}\n",
    )
    top = _write(
        tmp_path / "b" / "top.yaml", f"base: ../a/{middle.name}\nsimulation: {{seed: 4}}\n"
    )
    motion = load_scenario(top).settings.simulation.mothership_motion
    assert motion.kind is MotionKind.DRIFTING and motion.prescribed is None
    assert motion.drifting.speed_m_s == 0.2
    assert load_scenario(top).settings.simulation.seed == 4


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("base: missing.yaml\n", r"child\.yaml: base: expected an existing scenario file"),
        ("base: child.yaml\n", r"child\.yaml: base: expected no cycle"),
        ("base: [1]\n", r"child\.yaml: base: expected the path of a scenario file"),
        (f"base: {PAPER}\nsimulation: {{seeed: 1}}\n", r"child\.yaml: simulation\.seeed: unknown"),
        (f"base: {PAPER}\nsensors: {{usbl: {{dropout_prob: 1.5}}}}\n", r"usbl\.dropout_prob"),
    ],
)
def test_broken_base_chain_names_the_file_and_key(tmp_path, text, message):
    child = _write(tmp_path / "child.yaml", text)
    with pytest.raises(ConfigError, match=message):
        load_scenario(child)


def test_a_cycle_through_two_files_is_an_error(tmp_path):
    _write(tmp_path / "one.yaml", "base: two.yaml\n")
    _write(tmp_path / "two.yaml", "base: one.yaml\n")
    with pytest.raises(ConfigError, match=r"base: expected no cycle"):
        load_scenario(tmp_path / "one.yaml")


def test_the_suite_has_its_scenarios_and_each_loads_with_a_title():
    assert len(SCENARIOS) >= 8
    titles = [load_scenario(path).settings.title for path in SCENARIOS]
    assert all(titles) and len(set(titles)) == len(titles)
