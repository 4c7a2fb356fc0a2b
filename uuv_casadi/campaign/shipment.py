"""What a campaign ships to its workers, so that a worker needs no shared file system.

A `Shipment` holds the resolved scenario (data, not paths: its vehicle and mother-ship
parameters are already loaded), the compiled solver libraries of the campaign's MPC
controllers as bytes (whole content-hashed cache entries) and, for the SIL controller, the
`uuv_sil` program (found on the worker by its content key, so it needs neither a compiler
nor DAQP's sources there). The parent builds it once; Dask
moves it to each worker once; a worker installs the solvers into its own cache
($UUV_CASADI_BUILD_DIR or its default) the first time it runs a trial, and then builds its
controllers exactly as the parent would, loading instead of compiling. A worker whose C
compiler differs from the parent's (another cache key) compiles the same generated C once.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from uuv_casadi.codegen.cache import build_root
from uuv_casadi.codegen.compiled import cache_entry, install_cache_entry
from uuv_casadi.codegen.compiler import CodegenError
from uuv_casadi.codegen.controller_export import install_sil_program, shipped_sil_program
from uuv_casadi.codegen.entries import ShippedEntry
from uuv_casadi.controller.interface import ControllerKind
from uuv_casadi.scenario import Scenario
from uuv_casadi.simulation.mission_loop import plant_integrator, sensor_ticks
from uuv_casadi.simulation.registry import build_controller, sil_build


@dataclass(frozen=True)
class Shipment:
    """The base scenario of a campaign (its seed applied) and its cache entries by folder
    name: the solver libraries and the `uuv_sil` programs, each with the SHA-256 of every
    file as the parent built it (checked by the worker before anything is written)."""

    scenario: Scenario
    solvers: dict[str, ShippedEntry] = field(default_factory=dict)
    programs: dict[str, ShippedEntry] = field(default_factory=dict)


def pack(scenario: Scenario, controllers: Sequence[str]) -> Shipment:
    """Build each controller once here (compiling its solvers into this process's cache if
    needed), and the plant's integrator for each of its control periods, and ship the cache
    entries they were loaded from, and the SIL program."""
    libraries: list[Path] = []
    periods: set[float] = set()
    programs: dict[str, ShippedEntry] = {}
    for name in controllers:
        if ControllerKind(name) is ControllerKind.SIL:
            program = sil_build(scenario)  # its own process: the program, not a library
            programs[program.parents[1].name] = shipped_sil_program(program)
            periods |= {spec.dt for spec in scenario.mpc.phases.values()}
            continue
        controller = build_controller(scenario, ControllerKind(name))
        libraries += controller.libraries
        periods |= controller.periods
        controller.close()
    plant = plant_integrator(scenario)
    tick = scenario.settings.simulation.sensor_tick_s
    for dt in sorted(periods):
        plant.grid_function(dt, sensor_ticks(dt, tick))
    libraries += plant.libraries()
    entries = {lib.parent.name: cache_entry(lib) for lib in libraries}
    return Shipment(scenario, entries, programs)


_installed: set[tuple[Path, str]] = set()
_lock = threading.Lock()


def unpack(shipment: Shipment) -> Scenario:
    """Install the shipped solvers and programs into this process's cache (once per
    process and folder); returns the scenario. A malformed or altered entry is a one-line
    `CodegenError` naming it, and leaves nothing behind."""
    root = build_root()
    with _lock:
        for entries, install in (
            (shipment.solvers, install_cache_entry),
            (shipment.programs, install_sil_program),
        ):
            if not isinstance(entries, dict):
                raise CodegenError(f"a malformed shipment ({type(entries).__name__} of entries)")
            for name, entry in entries.items():
                if (root, name) not in _installed:
                    install(name, entry, root)
                    _installed.add((root, name))
    return shipment.scenario
