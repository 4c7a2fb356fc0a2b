"""Processor-in-the-loop: the C runtime on the emulated Cortex-M7 board flies the paper
scenario's first 35 s (both phases: the switch comes at 28.8 s) exactly as `uuv_sil` does
on the host, with its memory static and its steps counted on the target."""

from __future__ import annotations

import dataclasses
import shutil

import numpy as np
import pytest

from uuv_casadi.codegen.compiler import CodegenError
from uuv_casadi.codegen.pil_image import PilImage, pil_image
from uuv_casadi.controller.interface import ControllerKind, ControllerLost
from uuv_casadi.controller.pil import PilController
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.simulation.mission_loop import run_mission
from uuv_casadi.simulation.registry import build_controller

from .conftest import HEAP_SYMBOLS, image_identifiers, kill_after

pytestmark = pytest.mark.slow
TOOLS = ("arm-none-eabi-gcc", "arm-none-eabi-size", "arm-none-eabi-nm", "qemu-system-arm")
STACK_BYTES = 64 * 1024  # the linker script's STACK_SIZE


def _need_tools() -> None:
    for tool in TOOLS:
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} not installed")


@pytest.fixture(scope="module")
def flights(scenario):
    """The first 35 s flown by `uuv_sil` and by the board: (result, controller) each."""
    _need_tools()
    sim = dataclasses.replace(scenario.settings.simulation, duration_s=35.0)
    short = dataclasses.replace(
        scenario, settings=dataclasses.replace(scenario.settings, simulation=sim)
    )
    flown = {}
    for kind in (ControllerKind.SIL, ControllerKind.PIL):
        controller = build_controller(short, kind)
        try:
            flown[kind] = (run_mission(short, controller, kind), controller)
        finally:
            controller.close()
    return flown


def test_the_board_flies_as_the_host_runtime(flights):
    """Every logged column but the timings equals the SIL run's to 1e-6 (both phases)."""
    (sil, _), (pil, board) = flights[ControllerKind.SIL], flights[ControllerKind.PIL]
    a, b = sil.timeseries(), pil.timeseries()
    assert len(a["t"]) == len(b["t"]) > 150
    assert set(board.target["phases"]) == {Phase.LONG.value, Phase.SHORT.value}
    for name, column in a.items():
        if name == "solve_ms" or column.dtype.kind not in "fb":
            continue
        np.testing.assert_allclose(b[name], column, rtol=1e-6, atol=1e-6, err_msg=name)


def test_the_board_reports_its_budget_and_memory(flights):
    """Instructions per step per phase (the board's clock under -icount shift=0), their
    share of the period at the reference clock, the image and its stack's high water."""
    _, board = flights[ControllerKind.PIL]
    target = board.target
    for phase, figures in target["phases"].items():
        counts = figures["instructions"]
        # a step is the kernels, the factor and at least one DAQP iteration: ~0.6 M on
        # every build measured (scripts/emulated_instruction_counts.py counts it apart)
        assert 2e5 < counts["median"] <= counts["p99"] <= counts["max"] < 5e6, (phase, counts)
        period = board.phase_specs[Phase(phase)].dt
        share = counts["max"] / target["reference_clock_hz"] / period
        assert figures["max_share_of_period"] == pytest.approx(share)
        # the worst case, at the step's iteration limit, still fits the period
        assert figures["instructions_per_iteration"] > 0, figures
        assert figures["instructions_without_iterations"] < counts["median"]
        assert figures["iteration_limit"] == board.iteration_limits[Phase(phase)]
        assert figures["worst_case_share_of_period"] < 1.0, figures
    assert 0 < target["stack_high_water_bytes"] < STACK_BYTES
    sizes = target["image_bytes"]
    assert sizes["text"] > 50_000 and sizes["bss"] > STACK_BYTES, sizes


def test_the_image_links_no_heap(flights):
    """No allocator in the image: not among its symbols, nor in its link map's image."""
    _, board = flights[ControllerKind.PIL]
    elf = board.image.elf
    linked, mapped = image_identifiers(elf, elf.parent / "pil.map")
    assert linked and not linked & HEAP_SYMBOLS, linked & HEAP_SYMBOLS
    assert "uuv_controller_step" in mapped and not mapped & HEAP_SYMBOLS


def test_a_missing_cross_tool_is_one_line(scenario, qp_solvers, monkeypatch):
    """Without QEMU on PATH the build stops before anything is written, naming the
    Debian packages."""
    real = shutil.which
    monkeypatch.setattr(
        shutil, "which", lambda tool, *a, **k: None if tool == "qemu-system-arm" else real(tool)
    )
    with pytest.raises(CodegenError) as error:
        pil_image(qp_solvers, scenario.vehicle, scenario.mpc.with_lag, str(scenario.path))
    message = str(error.value)
    assert "\n" not in message and "qemu-system-arm" in message
    assert "gcc-arm-none-eabi" in message and "libnewlib-arm-none-eabi" in message


def test_a_dead_or_killed_board_ends_the_run_as_controller_lost(scenario, flights, tmp_path):
    """An image QEMU cannot boot is lost at the handshake; a board killed mid-flight ends
    the mission as `controller_lost`, its rows up to then kept."""
    _, board = flights[ControllerKind.PIL]
    dead = tmp_path / "dead.elf"
    dead.write_bytes(b"not an image")
    with pytest.raises(ControllerLost, match=r"dead\.elf"):
        PilController(PilImage(dead, {}), tuple(scenario.mpc.phases), board.iteration_limits)
    controller = PilController(board.image, tuple(scenario.mpc.phases), board.iteration_limits)
    result = run_mission(
        scenario, controller, ControllerKind.PIL, on_progress=kill_after(controller, 5.0)
    )
    controller.close()
    assert result.failure_cause == "controller_lost" and not result.success
    assert "pil.elf" in result.error and 4.5 < result.rows[-1]["t"] <= 5.5
