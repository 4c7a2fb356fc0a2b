"""The step's budget on a target (`codegen.budget`, a scenario's ``target:``)."""

from __future__ import annotations

import shutil

import casadi as ca
import pytest
import yaml

from uuv_casadi import cli
from uuv_casadi.codegen.budget import (
    INSTRUCTIONS_PER_OP,
    INSTRUCTIONS_PER_OP_RANGE,
    Figure,
    PhaseCost,
    TargetBudget,
    budget_lines,
    callgrind_instructions,
    operation_count,
    phase_cost,
    runtime_state_bytes,
)
from uuv_casadi.errors import ConfigError
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.scenario import load_scenario

from .conftest import PAPER


def _cost(instructions: float, text: float = 1000.0, ram: float = 1000.0) -> PhaseCost:
    return PhaseCost("long", 0.25, Figure(instructions, "given"), Figure(text, "given"),
                     Figure(ram, "given"))  # fmt: skip


def test_the_step_time_is_instructions_over_clock_against_share_times_period():
    """1 MHz, half of a 250 ms period: 125 ms allowed; 100k instructions take 100 ms (40 %
    of the period, fits), 130k take 130 ms (52 %, over)."""
    target = TargetBudget(name="slow", clock_hz=1e6, cpu_share=0.5)
    line, over = budget_lines(_cost(100e3), target)
    assert over == []
    assert "= 100.00 ms on slow@1MHz, 40.0 % of 250 ms (budget 50 %)" in line
    line, over = budget_lines(_cost(130e3), target)
    assert len(over) == 1
    assert "130.00 ms on slow@1MHz is 52.0 % of its 250 ms period" in over[0]
    assert "over the budget of 50 % (125.00 ms)" in over[0]


@pytest.mark.parametrize(("text", "ram", "over"), [(4096, 4096, 0), (4097, 4096, 1),
                                                   (4096, 4097, 1), (5000, 5000, 2)])  # fmt: skip
def test_text_and_work_arrays_warn_only_above_their_budget(text, ram, over):
    target = TargetBudget(ram_bytes=4096, text_bytes=4096)
    line, warnings = budget_lines(_cost(1.0, text, ram), target)
    assert len(warnings) == over
    assert "of 4.0 KB" in line


def test_an_mx_call_counts_the_called_functions_operations():
    x = ca.SX.sym("x", 3)
    kernel = ca.Function("kernel", [x], [ca.sin(x) * x + 2])
    y = ca.MX.sym("y", 3)
    caller = ca.Function("caller", [y], [kernel(kernel(y)) + y])
    others = sum(caller.instruction_id(k) != ca.OP_CALL for k in range(caller.n_instructions()))
    assert operation_count(kernel) == kernel.n_instructions()
    assert operation_count(caller) == 2 * kernel.n_instructions() + others


@pytest.mark.parametrize(
    ("given", "key", "expected"),
    [({"clock_hz": -480e6}, "target.clock_hz", "expected a clock > 0 Hz"),
     ({"cpu_share": 1.5}, "target.cpu_share", "expected a share of the period in (0, 1]"),
     ({"cpu_share": 0}, "target.cpu_share", "expected a share of the period in (0, 1]"),
     ({"ram_bytes": 0}, "target.ram_bytes", "expected bytes > 0"),
     ({"ram": 1}, "target.ram", "unknown key")],
)  # fmt: skip
def test_a_bad_target_is_one_line_naming_file_and_key(tmp_path, capsys, given, key, expected):
    path = _paper_with_target(tmp_path, given)
    with pytest.raises(ConfigError, match=f"{key}: {expected}".replace("(", r"\(")):
        load_scenario(path)
    assert cli.main(["check", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and str(path) in err and key in err


def _paper_with_target(tmp_path, target: dict):
    data = yaml.safe_load(PAPER.read_text())
    data["vehicle"] = str((PAPER.parent / data["vehicle"]).resolve())
    data["mothership"] = str((PAPER.parent / data["mothership"]).resolve())
    data["target"] = target
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_check_warns_for_a_tight_target_and_not_for_the_default(tmp_path, capsys):
    """The paper vehicle's step fits the default Cortex-M7 (docs/benchmarks.md: 0.66 M
    instructions, 61 / 58 KB text, 37 / 51 KB work arrays); on a 10 MHz part the estimate
    (about 0.6 M instructions, 60 ms) is over a tenth of the short phase's 100 ms."""
    assert cli.main(["check", str(PAPER)]) == 0
    err = capsys.readouterr().err
    assert "budget long: " in err and "budget short: " in err
    assert "warning: budget:" not in err
    path = _paper_with_target(tmp_path, {"name": "tiny", "clock_hz": 10e6})
    assert cli.main(["check", str(path)]) == 0
    err = capsys.readouterr().err
    warned = [line for line in err.splitlines() if line.startswith("warning: budget:")]
    assert len(warned) == 2 and all("on tiny@10MHz" in line for line in warned)
    assert "short phase step" in warned[1] and "over the budget of 10 % (10.00 ms)" in warned[1]


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_the_estimate_brackets_callgrinds_count_of_the_built_step(paper_export, qp_solvers):
    """The session's paper export (already built): callgrind's instructions per step on its
    example records lie within the estimate's calibrated spread."""
    for phase in Phase:
        solver = qp_solvers[phase]
        folder = paper_export / phase.value
        records = folder / "example_input.txt"
        count = sum(1 for line in records.read_text().splitlines() if line.strip())
        measured = callgrind_instructions(folder / f"{solver.symbol}_example", records, count)
        estimate = phase_cost(solver).instructions.value
        per_op = measured / estimate * INSTRUCTIONS_PER_OP  # callgrind's, per operation
        low, high = INSTRUCTIONS_PER_OP_RANGE
        assert low / 1.05 <= per_op <= high * 1.05, (phase, measured, estimate)


def test_the_runtime_state_is_what_the_ram_budget_holds_when_measured():
    """The runtime's state holds the largest phase's work arrays and its own buffers: with
    it measured, RAM is checked on it, not on the phase's work arrays alone."""
    target = TargetBudget(ram_bytes=4096)
    cost = _cost(1.0, 1000.0, 3000.0)
    assert budget_lines(cost, target)[1] == []
    with_state = PhaseCost(cost.phase, cost.period_s, cost.instructions, cost.text, cost.ram,
                           Figure(5000.0, "given"))  # fmt: skip
    line, over = budget_lines(with_state, target)
    assert "runtime state with them 4.9 KB of 4.0 KB" in line
    assert len(over) == 1 and "RAM budget of 4.0 KB" in over[0]


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None, reason="no arm-none-eabi-gcc")
def test_the_runtime_state_holds_the_largest_phases_work_arrays(paper_export, qp_solvers):
    """sizeof(uuv_controller_state) on the Cortex-M7: the largest phase's work arrays (its
    `w`, `iw`, `arg` and `res` members) plus the runtime's buffers, a few KB (the paper
    vehicle's inputs, outputs and plan over a 60-step horizon)."""
    state = runtime_state_bytes(paper_export)
    largest = max(phase_cost(s).ram.value for s in qp_solvers.values())
    assert largest < state < largest + 16 * 1024


def test_the_budget_checks_the_text_of_the_targets_cpu():
    """codegen's measured text is the target board's object size: the Cortex-M4F's
    single-precision build for an mps2-an386 target, the Cortex-M7's otherwise."""
    from pathlib import Path

    from uuv_casadi.codegen.firmware import Board
    from uuv_casadi.codegen.package import Package
    from uuv_casadi.formulation.phase import Phase

    memory = {Phase.LONG: {"cortex_m7": {"step": {"text": 7000}},
                           "cortex_m4f_single": {"step": {"text": 4000}}}}  # fmt: skip
    package = Package(Path("."), {Phase.LONG: None}, memory, {}, Path("."), {Phase.LONG: 1e5}, 99)
    assert package.measured()[Phase.LONG] == (1e5, 7000, 99)
    assert package.measured(Board.MPS2_AN386)[Phase.LONG] == (1e5, 4000, 99)
