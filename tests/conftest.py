"""Shared fixtures: the shipped parameter files, loaded once; one build cache for the whole
session; the documentation's commands, each run once (what they build is shared)."""

from __future__ import annotations

import dataclasses
import os
import re
import subprocess
from pathlib import Path

import pytest
import yaml

from uuv_casadi.cli import build_parser
from uuv_casadi.controller.interface import ControllerKind, Measurement, Reference
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.solvers import Execution, PhaseSolver, build_phase_solvers
from uuv_casadi.mission.state_machine import MissionConfig
from uuv_casadi.model.mothership import load_mothership
from uuv_casadi.model.mothership_motion import (
    MothershipMotionConfig,
    MotionKind,
    PrescribedMotion,
)
from uuv_casadi.model.params import VehicleParams
from uuv_casadi.model.vehicle import load_vehicle
from uuv_casadi.scenario import InitialPose, load_scenario
from uuv_casadi.simulation.mission_loop import run_mission
from uuv_casadi.simulation.registry import build_controller

from .docs_blocks import RUN, DocsRunner, commands, failure

ROOT = Path(__file__).resolve().parents[1]
VEHICLE_FILE = ROOT / "models" / "han2025_uuv.yaml"
MOTHERSHIP_FILE = ROOT / "models" / "mothership.yaml"
PAPER = ROOT / "configs" / "paper_docking.yaml"


def short_paper_scenario():
    """The paper scenario shortened: the UUV starts 2 m above the fork of a mother ship that
    drifts and sinks slowly, so a docking takes about a minute of simulated time; the MPC
    runs in CasADi (nothing to compile)."""
    scenario = load_scenario(PAPER)
    cfg = scenario.settings
    motion = MothershipMotionConfig(
        kind=MotionKind.PRESCRIBED,
        prescribed=PrescribedMotion(x="5 + 0.01*t", y="5", z="13 + 0.002*t", psi="radians(0.1*t)"),
    )
    sim = dataclasses.replace(
        cfg.simulation,
        duration_s=150.0,
        uuv_start=InitialPose(position_m=(5.0, 5.0, 8.6), heading_deg=0.0),
        mothership_motion=motion,
    )
    mission = MissionConfig(long_range_offset_m=2.0, hover_offset_m=1.5, descent_rate_m_s=0.1)
    controllers = dataclasses.replace(cfg.controllers, qlpv_backend=Execution.CASADI)
    settings = dataclasses.replace(cfg, simulation=sim, mission=mission, controllers=controllers)
    return dataclasses.replace(scenario, settings=settings)


#: Both phases 5 steps long with 2 moves and every output constraint kept (the paper's
#: everything else): a phase compiles in about a second. For tests of a mechanism (files
#: written, a JSON's keys, a frame layout), not of the paper's figures.
TINY_PHASE = {"horizon": 5, "moves": 2, "constraint_stride": 1}


def tiny_mpc(data: dict) -> None:
    """A `scenario_variant` edit: every phase `TINY_PHASE`."""
    for spec in data["mpc"]["phases"].values():
        spec.update(TINY_PHASE)


def tiny_solvers(scenario) -> dict[Phase, PhaseSolver]:
    """The scenario's phase solvers with every phase `TINY_PHASE`."""
    phases = {p: dataclasses.replace(s, **TINY_PHASE) for p, s in scenario.mpc.phases.items()}
    return build_phase_solvers(scenario.vehicle, dataclasses.replace(scenario.mpc, phases=phases))


def scenario_variant(tmp_path: Path, edit) -> Path:
    """A copy of the paper scenario edited by `edit(data)`, with absolute model paths."""
    data = yaml.safe_load(PAPER.read_text())
    edit(data)
    data["vehicle"] = str(VEHICLE_FILE)
    data["mothership"] = str(MOTHERSHIP_FILE)
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture(scope="session", autouse=True)
def build_cache(tmp_path_factory: pytest.TempPathFactory):
    """The session's solver cache ($UUV_CASADI_BUILD_DIR, which every subprocess inherits):
    a solver, plant grid or SIL program is compiled once per content hash and every later
    test, module or CLI run of the same one loads it. Empty at the start (CI is cold and
    nothing is read from the checkout's build/); a UUV_CASADI_BUILD_DIR already set is used
    as it is."""
    preset = os.environ.get("UUV_CASADI_BUILD_DIR")
    if preset:
        yield Path(preset)
        return
    root = tmp_path_factory.mktemp("build-cache")
    os.environ["UUV_CASADI_BUILD_DIR"] = str(root)
    try:
        yield root
    finally:
        os.environ.pop("UUV_CASADI_BUILD_DIR", None)


@pytest.fixture(scope="session")
def docs(tmp_path_factory: pytest.TempPathFactory) -> DocsRunner:
    """The session's runs of the documentation's shell blocks (`tests/docs_blocks.py`)."""
    return DocsRunner(tmp_path_factory)


@pytest.fixture(scope="session")
def paper_export(docs: DocsRunner) -> Path:
    """The paper scenario's C export as docs/codegen.md builds it: its block's
    `uuv-casadi codegen configs/paper_docking.yaml --out export` (each phase, DAQP's sdist
    sources in daqp/, the controller runtime, the Cortex-M7 firmware) and its `make` of each
    phase for this machine, run once for the session; `test_docs_commands` checks the same
    run. Tests copy it (`shutil.copytree` keeps the times: make finds it up to date) before
    changing anything in it."""
    for block in RUN:
        for command in commands(block.text) if block.page.name == "codegen.md" else ():
            if command[:2] == ["uuv-casadi", "codegen"]:
                args = build_parser().parse_args(command[1:])
                assert args.config == "configs/paper_docking.yaml", command
                proc = docs.run(block)
                assert proc.returncode == 0, failure(block, proc)
                return docs.workdir(block.page) / args.out
    raise AssertionError("docs/codegen.md runs no `uuv-casadi codegen`")


@pytest.fixture(scope="session")
def vehicle() -> VehicleParams:
    return load_vehicle(VEHICLE_FILE)


@pytest.fixture(scope="session")
def mothership():
    return load_mothership(MOTHERSHIP_FILE)


@pytest.fixture(scope="session")
def scenario():
    return load_scenario(PAPER)


@pytest.fixture(scope="session")
def qp_solvers(scenario):
    return build_phase_solvers(scenario.vehicle, scenario.mpc)


class Recording:
    """A controller that records what the mission loop asked of it."""

    def __init__(self, inner) -> None:
        self.inner, self.steps, self._phase = inner, [], Phase.LONG

    next_spec = property(lambda self: self.inner.next_spec)
    failures = property(lambda self: self.inner.failures)

    def set_phase(self, phase: Phase) -> None:
        self._phase = phase
        self.inner.set_phase(phase)

    def step(self, measurement: Measurement, reference: Reference):
        self.steps.append((self._phase, measurement, reference))
        return self.inner.step(measurement, reference)


@pytest.fixture(scope="session")
def recorded(scenario):
    """(phase, measurement, reference) of the paper mission's first 45 s (the phase swap is
    at 28.75 s) as the loop handed them to the in-process C controller."""
    simulation = dataclasses.replace(scenario.settings.simulation, duration_s=45.0)
    short = dataclasses.replace(
        scenario, settings=dataclasses.replace(scenario.settings, simulation=simulation)
    )
    recorder = Recording(build_controller(short, ControllerKind.QLPV_MPC))
    run_mission(short, recorder, ControllerKind.QLPV_MPC)
    phases = [p for p, _, _ in recorder.steps]
    assert Phase.LONG in phases and Phase.SHORT in phases
    return recorder.steps


#: newlib's allocator: none of these may be linked into a firmware image.
HEAP_SYMBOLS = {"malloc", "_malloc_r", "calloc", "realloc", "free", "_free_r", "_sbrk", "_sbrk_r"}


def image_identifiers(elf: Path, link_map: Path) -> tuple[set[str], set[str]]:
    """An image's symbols (``arm-none-eabi-nm``) and the identifiers its link map places
    in the image (whole identifiers: `free_response` is no `_free_r`)."""
    nm = subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True, check=True)
    linked = {line.split()[-1] for line in nm.stdout.splitlines() if line.strip()}
    image = link_map.read_text().split("Linker script and memory map")[1]
    return linked, set(re.findall(r"[A-Za-z_]\w*", image))


def kill_after(controller, t_kill: float):
    """An `on_progress` callback that kills an out-of-process controller's process once
    the mission passes `t_kill` [s]."""

    def kill(t: float) -> None:
        if t > t_kill and controller._proc.poll() is None:
            controller._proc.kill()

    return kill


def assert_refused_in_one_line(path: Path, key: str, expected: str) -> None:
    """`load_scenario(path)` refuses the file with one line naming it, `key` and
    `expected` (the bad-input rule every config key follows)."""
    from uuv_casadi.errors import ConfigError

    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message
    assert f": {key}: " in message and expected in message, message
