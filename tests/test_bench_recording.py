"""The benchmark's cached recording: the scenario's own flight (its vehicle, start, current,
mother ship and hover offset), keyed by what determines it; written once, read back equal,
each stored array decompressed once (indexing the archive per step and input kept a whole
decompressed array alive per slice: 6 GB of resident memory for a 1200-step recording)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

import uuv_casadi.bench as bench
from uuv_casadi.codegen.export import example_inputs
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.mission.geometry import docking_reference
from uuv_casadi.model.thrusters import control_layout
from uuv_casadi.scenario import InitialPose, load_scenario
from uuv_casadi.simulation.tracking import TrackingRecord

from .conftest import ROOT, tiny_solvers

BLUEROV2 = ROOT / "configs" / "bluerov2_docking.yaml"


def test_recording_is_read_back_with_one_decompression_per_array(
    scenario, qp_solvers, tmp_path, monkeypatch
):
    monkeypatch.setenv("UUV_CASADI_BUILD_DIR", str(tmp_path))
    record = TrackingRecord()
    for phase, solver in qp_solvers.items():
        steps = example_inputs(solver, 7)
        record.inputs += steps
        record.phases += [phase] * len(steps)
    monkeypatch.setattr(bench, "tracking_run", lambda *args: record)
    written = bench.recorded_inputs(scenario, qp_solvers)

    reads = []
    real_load = np.load

    class Counting:
        def __init__(self, archive):
            self.archive, self.files = archive, archive.files

        def __getitem__(self, name):
            reads.append(name)
            return self.archive[name]

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.archive.close()

    monkeypatch.setattr(bench.np, "load", lambda path: Counting(real_load(path)))
    read = bench.recorded_inputs(scenario, qp_solvers)
    assert (
        len(reads)
        == len(set(reads))
        == len(Counting(real_load(next(tmp_path.glob("*.npz")))).files)
    )
    for phase in Phase:
        assert len(read[phase]) == len(written[phase]) == 7
        for a, b in zip(read[phase], written[phase], strict=True):
            for x, y in zip(a.values(), b.values(), strict=True):
                np.testing.assert_array_equal(
                    np.asarray(x, dtype=float), np.asarray(y, dtype=float)
                )


def test_recording_flies_the_configs_vehicle_from_its_start(tmp_path, monkeypatch):
    """bluerov2_docking.yaml's recording starts at its `uuv_start` (not the paper's 6 m
    depth), commands the BlueROV2's six generalised forces (the paper vehicle has five) and
    tracks its own station `mission.hover_offset_m` (0.5 m, not the paper's 2 m) above the
    docking point."""
    monkeypatch.setenv("UUV_CASADI_BUILD_DIR", str(tmp_path))
    scenario = load_scenario(BLUEROV2)
    solvers = tiny_solvers(scenario)  # the tracking is not judged here, only its inputs
    recorded = bench.recorded_inputs(scenario, solvers, duration_s=4.0)
    assert {p: len(steps) for p, steps in recorded.items()} == {Phase.LONG: 8, Phase.SHORT: 20}

    control = control_layout(scenario.vehicle)
    start = scenario.settings.simulation.uuv_start
    first = recorded[Phase.LONG][0]
    x = np.asarray(first.x, dtype=float).ravel()
    np.testing.assert_array_equal(x[control.state.index(("x", "y", "z"))], start.position_m)
    assert x[control.state.index(("psi",))][0] == math.radians(start.heading_deg)
    assert start.position_m != (0.0, 0.0, 6.0)
    for steps in recorded.values():
        for step in steps:
            assert np.asarray(step.u_start).size == np.asarray(step.u_end).size == 6

    sim, offset = scenario.settings.simulation, scenario.settings.mission.hover_offset_m
    dt = scenario.mpc.phases[Phase.LONG].dt
    ship = sim.mothership_motion.build(sim.current.velocity_ned()).poses(np.array([dt]))
    ref = np.asarray(first.ref, dtype=float)[:, 0]

    def target(height_m: float) -> np.ndarray:
        eta = docking_reference(ship, scenario.mothership, scenario.vehicle, height_m)
        return eta[0, control.outputs_in_eta]

    np.testing.assert_allclose(ref[:3], target(offset)[:3], atol=1e-12)
    assert abs(ref[2] - target(2.0)[2]) > 1.0

    again = bench.recorded_inputs(scenario, solvers, duration_s=4.0)  # read from the cache
    np.testing.assert_array_equal(np.asarray(again[Phase.LONG][0].x, dtype=float).ravel(), x)
    assert len(list(tmp_path.glob("record-*.npz"))) == 1


def test_recording_key_follows_the_scenario(scenario, qp_solvers):
    """Another start, current or offset is another recording; the span is capped at the
    scenario's simulated time and switches phase halfway (the paper's: 240 s, at 120 s)."""
    key = bench.recording_key(scenario, qp_solvers)
    sim, mission = scenario.settings.simulation, scenario.settings.mission
    edits = {
        "start": dataclasses.replace(
            scenario.settings,
            simulation=dataclasses.replace(sim, uuv_start=InitialPose(position_m=(0, 0, 7))),
        ),
        "current": dataclasses.replace(
            scenario.settings,
            simulation=dataclasses.replace(
                sim, current=dataclasses.replace(sim.current, speed_kn=0.4)
            ),
        ),
        "offset": dataclasses.replace(
            scenario.settings, mission=dataclasses.replace(mission, hover_offset_m=1.0)
        ),
    }
    for name, settings in edits.items():
        edited = dataclasses.replace(scenario, settings=settings)
        assert bench.recording_key(edited, qp_solvers) != key, name
    assert bench.record_span(scenario) == (240.0, 120.0)
    short = dataclasses.replace(
        scenario,
        settings=dataclasses.replace(
            scenario.settings, simulation=dataclasses.replace(sim, duration_s=100.0)
        ),
    )
    assert bench.record_span(short) == (100.0, 50.0)
