"""The Python–C boundary is stated once (`codegen.abi`): no side types an index into a step
argument, a sub-result or a SIL frame, and a `uuv_sil` built with its frames' fields
shuffled reads every request field where Python wrote it and flies exactly as the default
build does."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from uuv_casadi.codegen.abi import STEP_IN, STEP_OUT, RuntimeSizes, runtime_structs, sil_frames
from uuv_casadi.codegen.controller_export import sil_program
from uuv_casadi.controller.interface import Reference
from uuv_casadi.controller.sil import SilController
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.signature import STEP_INPUTS, STEP_OUTPUTS
from uuv_casadi.model.layout import PAPER_CONTROL

from .conftest import tiny_solvers

PAPER_SIZES = RuntimeSizes.of(PAPER_CONTROL)

ROOT = Path(__file__).resolve().parents[1]
SHUFFLED = (3, 1, 4, 1, 5, 9, 2, 6, 5, 3, 5, 8, 9, 7)

#: A literal index into a step's arg/res, the glue's sub_arg/sub_res, or a frame's values.
C_INDEX = re.compile(r"\b(arg|res|sub_arg|sub_res|in|out)\[(\d+|N_IN \+ \d+)\]")
PY_INDEX = re.compile(r"\b(values|req|request|response|hello|first)\[\d+")


def test_no_hand_typed_boundary_index_remains():
    """grep: every boundary index in the C templates and the package comes from a name."""
    hits = []
    for path in (ROOT / "codegen" / "templates").rglob("*"):
        if path.is_file():
            hits += [f"{path}: {m.group(0)}" for m in C_INDEX.finditer(path.read_text())]
    for layer in ("formulation", "codegen", "controller"):  # where the boundary is crossed
        for path in (ROOT / "uuv_casadi" / layer).rglob("*.py"):
            hits += [f"{path}: {m.group(0)}" for m in PY_INDEX.finditer(path.read_text())]
    assert hits == []


def test_the_orders_are_the_signature():
    assert STEP_IN.names == STEP_INPUTS and STEP_OUT.names == STEP_OUTPUTS
    assert "#define UUV_STEP_IN_PSI_MS 6" in STEP_IN.c_defines()


def test_frames_tile_their_values_and_shuffle_to_another_order():
    """Each record's fields cover 0..size-1 once; a shuffle keeps the fields and sizes."""
    plain, shuffled = sil_frames(60, 4, 2, PAPER_SIZES), sil_frames(60, 4, 2, PAPER_SIZES, SHUFFLED)
    for a, b in ((plain.request, shuffled.request), (plain.response, shuffled.response)):
        covered = np.zeros(a.size, int)
        for name in a.names:
            covered[a.slice(name)] += 1
        assert np.all(covered == 1) and a.size == b.size
        assert set(a.fields) == set(b.fields) and a.fields != b.fields
    assert plain.request.size == 25 + 6 * 60 and plain.response.size == 21 + 4 + 5 * 60


def test_frames_carry_the_runtime_structs_fields():
    """A request is the measurement's and the reference's fields, a response the command's
    (plus the runtime's counters), each as many values as the struct holds; the structs'
    declarations are rendered from the same fields (the C side's only statement)."""
    structs = runtime_structs(60, 4, PAPER_SIZES)
    frames = sil_frames(60, 4, 2, PAPER_SIZES)
    carried = {"request": (structs.measurement, structs.reference), "response": (structs.command,)}
    for kind, records in carried.items():
        layout = getattr(frames, kind)
        fields = {f.name: f.count for record in records for f in record.fields}
        own = set(layout.names) - set(fields)
        assert own == (set() if kind == "request" else {"failures", "rejected", "solve_us"})
        for name in set(layout.names) - own:
            assert layout.field(name).count == fields[name], (kind, name)
    header = structs.c_types()
    for record in (structs.measurement, structs.reference, structs.command):
        assert f"}} {record.prefix};" in header
    assert "double pose[300];" in header and "int has_lag;" in header
    assert "uuv_hold hold;" in header and "UUV_SAFE_ZERO = 4," in header


def _random_request(layout, max_horizon: int, rng) -> tuple[np.ndarray, int]:
    """Random values; a horizon from -2 to 9 past the build's largest."""
    values = rng.normal(scale=100.0, size=layout.size)
    values[layout.slice("horizon")] = rng.integers(-2, max_horizon + 10)
    flags = int(rng.integers(0, 4)) | int(rng.integers(0, 3)) << 8
    return values, flags


def _echo_round_trip(controller: SilController, seed: int) -> int:
    """Random requests through ECHO: every field comes back where Python put it."""
    layout = controller.frames.request
    rng = np.random.default_rng(seed)
    for _ in range(50):
        values, flags = _random_request(layout, controller.max_horizon, rng)
        echoed, parsed = controller.echo(values, flags)
        sent = layout.unpack(values)
        horizon = sent["horizon"][0]
        expected = horizon if 1 <= horizon <= controller.max_horizon else -1
        assert echoed["horizon"][0] == expected
        for name in layout.names:
            if name != "horizon":
                np.testing.assert_array_equal(echoed[name], sent[name], err_msg=name)
        assert parsed == flags
    return len(layout.fields)


def _cut(reference: Reference, horizon: int) -> Reference:
    """The reference's first `horizon` steps."""
    pose, limit = reference.pose[:, :horizon], reference.depth_limit[:horizon]
    return Reference(pose, limit, reference.psi_ms)


@pytest.mark.slow
def test_a_shuffled_build_reads_and_answers_every_field_like_python(scenario, recorded):
    """The default build and one rendered with shuffled frame fields: the ECHO round trip
    of random frames field by field on both, and the same commands over a phase swap. The
    paper's phases with 5 steps (`tiny_solvers`: each build compiles in seconds; the frames
    are laid out by name whatever the horizon), flown on the paper mission's recorded
    measurements with each reference cut to the phase's horizon."""
    vehicle, with_lag = scenario.vehicle, scenario.mpc.with_lag
    solvers = tiny_solvers(scenario)
    phases = (Phase.LONG, Phase.SHORT)
    builds = {
        order: sil_program(solvers, vehicle, with_lag, "abi", frame_order=order)
        for order in (None, SHUFFLED)
    }
    assert builds[None] != builds[SHUFFLED]
    commands = {}
    for order, program in builds.items():
        controller = SilController(program, phases, frame_order=order)
        try:
            assert _echo_round_trip(controller, seed=7) == 7
            commands[order] = []
            for phase, m, r in recorded[100:130]:  # the swap is at step 115
                controller.set_phase(phase)
                horizon = controller.next_spec.horizon
                commands[order].append(controller.step(m, _cut(r, horizon)))
        finally:
            controller.close()
    for a, b in zip(commands[None], commands[SHUFFLED], strict=True):
        assert (a.ok, a.phase, a.dt, a.hold) == (b.ok, b.phase, b.dt, b.hold)
        for name in ("tau_start", "tau_end", "slack", "y_pred"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert {c.phase for c in commands[None]} == set(phases)
    assert all(c.ok for c in commands[None])  # solved: the commands compared are answers
